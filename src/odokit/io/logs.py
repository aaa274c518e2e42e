"""Encoder logs: CSV files of wheel ticks or distances, read in chunks.

CSV encoder log (:func:`iter_log_chunks`): a header line, then one row per sample, comma
separated, each row with as many fields as the header. Columns (names configurable):
``t`` (timestamp, s, strictly increasing), and either ``ticks_left, ticks_right`` (tick
*increments* since the previous row; cumulative counts with ``cumulative=True``) or
``d_left, d_right`` (wheel distances in m). Read in chunks, so a log of any length is
processed in bounded memory; a gzip-compressed log is read as it is (``log.csv.gz``).

Cumulative counts of hardware counters that wrap around: give the counters' width,
``counter_bits`` (:mod:`odokit.core.counters`, signed or unsigned readings alike).
Without it, a jump of more than half a 16-bit range between two rows is rejected as a
wrap-around nobody said would happen (give ``counter_bits=64`` for counts that do not
wrap). Every error is a :class:`~odokit.errors.DataFormatError` naming the file and
the row (the header is row 1).

The trajectories computed from them are written by :mod:`odokit.io.trajectories`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odokit.core.checks import FloatArray
from odokit.core.counters import (
    WRAP_SUSPECT_TICKS,
    check_counter_bits,
    counter_increments,
    first_suspect_jump,
)
from odokit.errors import CounterError, DataFormatError, OdokitInputError
from odokit.io._csv import Chunk, CsvFile

__all__ = ["LogColumns", "iter_log_chunks", "log_header", "read_columns"]


@dataclass(frozen=True)
class LogColumns:
    """Which columns of a log hold what, and how the wheel columns count.

    ``counter_bits``: the width of the hardware counters of cumulative counts (they wrap
    around modulo ``2**counter_bits``); only with ``cumulative=True`` and ticks.
    """

    t: str = "t"
    left: str = "ticks_left"
    right: str = "ticks_right"
    distances: bool = False  # the columns hold metres rather than ticks
    cumulative: bool = False  # ticks are counts, not increments
    counter_bits: int | None = None

    def __post_init__(self) -> None:
        if self.counter_bits is None:
            return
        check_counter_bits(self.counter_bits)
        if self.distances or not self.cumulative:
            raise OdokitInputError(
                "`counter_bits` applies to cumulative tick counts only (cumulative=True, "
                "distances=False)"
            )


@dataclass
class _State:
    """What a chunk needs of the one before: its last time, row and counts."""

    t: float | None = None
    row: int = 1
    counts: tuple[float, float] | None = None


def iter_log_chunks(
    path: str | Path, columns: LogColumns = LogColumns(), chunk_rows: int = 100_000
) -> Iterator[tuple[FloatArray, FloatArray, FloatArray]]:
    """Yield ``(t, left, right)`` chunks of a CSV log (rows of the file, in order); with
    ``columns.cumulative``, ``left`` and ``right`` are the increments (0 at the first row).

    Raises :class:`~odokit.errors.DataFormatError` naming the file and row for a
    file that cannot be read (missing, not UTF-8, corrupt gzip), a header lacking a
    column, a row with more or fewer fields than the header, a value that is not a
    finite number, a time that does not increase, or a counter jump that cannot be right.
    """
    want = [columns.t, columns.left, columns.right]
    with CsvFile(path) as f:
        f.column_index(want, what=f"expected {','.join(want)}")
        state = _State()
        for chunk in f.chunks(chunk_rows * 32):  # about chunk_rows rows
            data = f.numbers(chunk, want)
            t, left, right = data[:, 0], data[:, 1], data[:, 2]
            _check_time(f.path, chunk, t, state)
            if columns.cumulative:
                left, right = _increments(f.path, chunk, columns, data[:, 1:], state)
            state.t, state.row = float(t[-1]), chunk.rows[-1]
            yield t, left, right
        if state.t is None:
            raise DataFormatError(f"{f.path}: no data rows")


def log_header(path: str | Path) -> list[str]:
    """The column names of a log's header (a byte-order mark dropped, gzip read)."""
    with CsvFile(path) as f:
        return list(f.header)


def read_columns(path: str | Path, names: Sequence[str]) -> tuple[FloatArray, ...]:
    """Whole columns of a log, by name (ground truth beside the encoders, say): finite
    numbers in rows of as many fields as the header; no meaning given to any column."""
    with CsvFile(path) as f:
        f.column_index(names)
        parts = [f.numbers(chunk, names) for chunk in f.chunks()]
    data = np.concatenate(parts) if parts else np.zeros((0, len(names)))
    return tuple(data[:, j].copy() for j in range(len(names)))


def _check_time(path: Path, chunk: Chunk, t: FloatArray, state: _State) -> None:
    full = t if state.t is None else np.concatenate(([state.t], t))
    bad = np.flatnonzero(np.diff(full) <= 0)
    if bad.size:
        k = int(bad[0]) + (1 if state.t is None else 0)  # index in the chunk
        if k == 0 and state.t is not None:  # the last row of the chunk before
            prev_t, prev_row = state.t, state.row
        else:
            prev_t, prev_row = float(t[k - 1]), chunk.rows[k - 1]
        raise DataFormatError(
            f"{path}: row {chunk.rows[k]}: time {float(t[k])!r} does not increase (row "
            f"{prev_row} has {prev_t!r}); timestamps must increase strictly"
        )


def _increments(
    path: Path, chunk: Chunk, columns: LogColumns, counts: FloatArray, state: _State
) -> tuple[FloatArray, FloatArray]:
    """The increments of cumulative counts (n, 2), checked (module docstring)."""
    prev = state.counts
    state.counts = (float(counts[-1, 0]), float(counts[-1, 1]))
    out = []
    for j, name in enumerate((columns.left, columns.right)):
        c = counts[:, j]
        if columns.counter_bits is not None:
            try:
                p = None if prev is None else int(prev[j])
                inc = counter_increments(c, columns.counter_bits, p, name).astype(np.float64)
            except CounterError as exc:
                raise DataFormatError(f"{path}: row {chunk.rows[exc.index]}: {exc}") from None
        else:
            inc = np.diff(c, prepend=c[:1] if prev is None else prev[j])
            k = None if columns.distances else first_suspect_jump(inc)
            if k is not None:
                raise DataFormatError(
                    f"{path}: row {chunk.rows[k]}: column {name} jumps by {inc[k]:.0f} ticks, "
                    f"more than half a 16-bit counter's range ({WRAP_SUSPECT_TICKS}): a "
                    "counter wrap-around? give the counters' width (--counter-bits N, "
                    "counter_bits=N), or 64 for counts that do not wrap"
                )
        out.append(inc)
    return out[0], out[1]

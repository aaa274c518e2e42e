"""Encoder logs: CSV files of wheel ticks or distances, read in chunks into wheel distances.

CSV encoder log: a header line, then one row per sample, comma separated, each row with as
many fields as the header. Columns (names configurable, :class:`LogColumns`): ``t``
(timestamp, strictly increasing; s, or the ``time_unit`` given), and either ``ticks_left,
ticks_right`` (tick *increments* since the previous row, whole or fractional; cumulative
counts with ``cumulative=True``) or ``d_left, d_right`` (wheel distances in m, with
``distances=True``). Read in chunks, so a log of any length is processed in bounded
memory; a gzip-compressed log is read as it is (``log.csv.gz``).

:func:`read_wheel_log` is the reading every command does: chunks of times in seconds and
wheel distances in metres (ticks turned into metres with the robot), each chunk checked
for motion no wheeled robot makes (:func:`odokit.core.plausibility.check_motion`, the
state carried from chunk to chunk), a refusal naming the row and the likely mistake with
its flag (cumulative counts read as increments: ``--cumulative``; times in ms or ns:
``--time-unit``; a wrong ``ticks_per_rev``). :func:`iter_log_chunks` is the raw reading
(the columns as numbers, cumulative counts turned into increments).

Cumulative counts of hardware counters that wrap around: give the counters' width,
``counter_bits`` (:mod:`odokit.core.counters`, signed or unsigned readings alike).
Without it, a jump of more than half a 16-bit range between two rows is rejected as a
wrap-around nobody said would happen (give ``counter_bits=64`` for counts that do not
wrap). Every error is a :class:`~odokit.errors.DataFormatError` (a refused motion an
:class:`~odokit.errors.ImplausibleInputError`) naming the file and the row: its line in the
file, the header being row 1.

The trajectories computed from them are written by :mod:`odokit.io.trajectories`.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from odokit.core.checks import FloatArray, quoted
from odokit.core.counters import (
    WRAP_SUSPECT_TICKS,
    check_counter_bits,
    counter_increments,
    first_suspect_jump,
)
from odokit.core.plausibility import DEFAULT_LIMITS, MotionLimits, MotionState, check_motion
from odokit.core.robot import DiffDrive
from odokit.errors import CounterError, DataFormatError, ImplausibleInputError, OdokitInputError
from odokit.io._csv import GZIP_ERRORS, MAX_LINE, Chunk, CsvFile, open_binary

__all__ = [
    "DEFAULT_COLUMNS",
    "MAX_CHUNK_ROWS",
    "TIME_UNITS",
    "LogColumns",
    "WheelChunk",
    "check_chunk_rows",
    "count_rows",
    "estimate_rows",
    "iter_log_chunks",
    "log_header",
    "read_columns",
    "read_wheel_log",
]

# the units a log's time column may be in, and their length in seconds
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
# the most rows read at a time: about 320 MB of text (32 bytes a row) and its numbers
MAX_CHUNK_ROWS = 10**7


@dataclass(frozen=True)
class LogColumns:
    """Which columns of a log hold what, and how they count.

    ``left``, ``right``: the wheel columns, by default ``ticks_left``, ``ticks_right``, or
    ``d_left``, ``d_right`` with ``distances``. ``counter_bits``: the width of the
    hardware counters of cumulative counts (they wrap around modulo
    ``2**counter_bits``); only with ``cumulative=True`` and ticks. ``time_unit``: the unit
    of the time column, one of :data:`TIME_UNITS`.
    """

    t: str = "t"
    left: str = ""
    right: str = ""
    distances: bool = False  # the columns hold metres rather than ticks
    cumulative: bool = False  # counts (or distances) since the start, not increments
    counter_bits: int | None = None
    time_unit: str = "s"

    def __post_init__(self) -> None:
        kind = "d" if self.distances else "ticks"
        for side in ("left", "right"):
            if not getattr(self, side):
                object.__setattr__(self, side, f"{kind}_{side}")
        if self.time_unit not in TIME_UNITS:
            raise OdokitInputError(
                f"Expected `time_unit` to be one of {', '.join(TIME_UNITS)}, got {self.time_unit!r}"
            )
        if self.counter_bits is None:
            return
        check_counter_bits(self.counter_bits)
        if self.distances or not self.cumulative:
            raise OdokitInputError(
                "--counter-bits applies to --cumulative tick counts (not --distances): "
                "`counter_bits` is for cumulative tick counts only (cumulative=True, "
                "distances=False)"
            )


DEFAULT_COLUMNS = LogColumns()  # t, ticks_left, ticks_right: increments, times in s


class WheelChunk(NamedTuple):
    """Consecutive rows of a log as :func:`read_wheel_log` yields them: times ``t`` (s),
    the wheel distances ``d_left``, ``d_right`` (m) of the cycle ending at each row's time,
    all shape (n,), and the rows' numbers in the file (the header is row 1)."""

    t: FloatArray
    d_left: FloatArray
    d_right: FloatArray
    rows: Sequence[int]


@dataclass
class _State:
    """What a chunk needs of the one before: its last time, row and counts."""

    t: float | None = None
    row: int = 1
    counts: tuple[float | int, float | int] | None = None


def iter_log_chunks(
    path: str | Path, columns: LogColumns = LogColumns(), chunk_rows: int = 100_000
) -> Iterator[tuple[FloatArray, FloatArray, FloatArray]]:
    """Yield ``(t, left, right)`` chunks of a CSV log (rows of the file, in order) as the
    file has them: ``t`` in the file's unit, the wheel columns in ticks or metres; with
    ``columns.cumulative``, ``left`` and ``right`` are the increments (0 at the first row).

    Raises :class:`~odokit.errors.DataFormatError` naming the file and row for a
    file that cannot be read (missing, not UTF-8, corrupt gzip), a header lacking a
    column, a row with more or fewer fields than the header, a value that is not a
    finite number, a time that does not increase, or a counter jump that cannot be right.
    :func:`read_wheel_log` is this in seconds and metres, checked for physical motion.
    """
    for t, left, right, _, _ in _read(path, columns, chunk_rows):
        yield t, left, right


def read_wheel_log(
    path: str | Path,
    robot: DiffDrive,
    columns: LogColumns = LogColumns(),
    *,
    chunk_rows: int = 100_000,
    limits: MotionLimits | None = DEFAULT_LIMITS,
) -> Iterator[WheelChunk]:
    """Yield a log's rows as :class:`WheelChunk` s: times in s, wheel distances in m.

    Parameters
    ----------
    path : str or Path
        The CSV log (module docstring), gzip or not.
    robot : DiffDrive
        Turns ticks into metres (not used for that with ``columns.distances``); its wheel
        base bounds the turn rate.
    columns : LogColumns
        The columns and how they count (names, ticks or distances, increments or
        cumulative, counter width, time unit).
    chunk_rows : int
        About this many rows a chunk, 1..:data:`MAX_CHUNK_ROWS`.
    limits : MotionLimits or None
        The bounds of :func:`odokit.core.plausibility.check_motion` (a robot file's
        ``limits``); None checks nothing.

    Raises
    ------
    DataFormatError
        As :func:`iter_log_chunks`.
    ImplausibleInputError
        Motion beyond ``limits``: one line naming the file, the row, what was found and the
        likely mistake with its flag.
    """
    unit = TIME_UNITS[columns.time_unit]
    state = MotionState()
    for t_raw, left, right, data, chunk in _read(path, columns, chunk_rows):
        t = t_raw * unit if unit != 1.0 else t_raw
        dl, dr = (left, right) if columns.distances else robot.wheel_distances(left, right)
        if limits is not None:
            try:
                state = check_motion(t, dl, dr, robot.wheel_base, limits, state)
            except ImplausibleInputError as exc:
                raise _mistake(Path(path), exc, chunk, t, data, robot, columns, limits) from None
        yield WheelChunk(t, dl, dr, chunk.rows)


def _read(
    path: str | Path, columns: LogColumns, chunk_rows: int
) -> Iterator[tuple[FloatArray, FloatArray, FloatArray, FloatArray, Chunk]]:
    """``(t, left, right, data, chunk)``: :func:`iter_log_chunks`'s chunks, the columns as
    read and the rows they come from."""
    check_chunk_rows(chunk_rows)
    want = [columns.t, columns.left, columns.right]
    with CsvFile(path) as f:
        f.column_index(want, what=f"expected {','.join(want)}")
        state = _State()
        for chunk in f.chunks(chunk_rows * 32):  # about chunk_rows rows
            data = f.numbers(chunk, want)
            t, left, right = data[:, 0], data[:, 1], data[:, 2]
            _check_time(f.path, chunk, t, state)
            if columns.cumulative:
                exact = None if columns.distances else f.integers(chunk, want[1:])
                counts = data[:, 1:] if exact is None else exact
                left, right = _increments(f.path, chunk, columns, counts, state)
            state.t, state.row = float(t[-1]), chunk.rows[-1]
            yield t, left, right, data, chunk
        if state.t is None:
            raise DataFormatError(f"{f.path}: no data rows")


def check_chunk_rows(chunk_rows: object) -> int:
    """``chunk_rows`` if it is a whole number in 1..:data:`MAX_CHUNK_ROWS`, else
    :class:`~odokit.errors.OdokitInputError`."""
    if (
        isinstance(chunk_rows, bool)
        or not isinstance(chunk_rows, int | np.integer)
        or not 1 <= chunk_rows <= MAX_CHUNK_ROWS
    ):
        raise OdokitInputError(
            f"Expected `chunk_rows` to be a whole number in 1..{MAX_CHUNK_ROWS}, got "
            f"{quoted(chunk_rows)}"
        )
    return int(chunk_rows)


def _mistake(
    path: Path,
    exc: ImplausibleInputError,
    chunk: Chunk,
    t: FloatArray,
    data: FloatArray,
    robot: DiffDrive,
    columns: LogColumns,
    limits: MotionLimits,
) -> ImplausibleInputError:
    """The one-line refusal of a log's motion: the file, the row, what was found and the
    likely mistake with its flag."""
    k = exc.index or 0
    if exc.quantity == "sample_interval":
        hint = _time_unit_hint(exc.value, columns, limits)
    elif not columns.cumulative and _plausible_if_cumulative(t, data, robot, columns, limits):
        hint = "cumulative counts read as increments? give --cumulative (cumulative=True)"
    elif columns.distances:
        hint = "the wheel columns are not in metres? --distances reads metres"
    elif exc.quantity == "wheel_acceleration":
        hint = "a jump in the counts at that row (a glitch, or a counter reset)?"
    else:
        hint = (
            "a wrong encoder resolution? check ticks_per_rev (ticks per wheel revolution), "
            "the wheel diameters and the wheel base (in m) of the robot file"
        )
    return ImplausibleInputError(
        f"{path}: row {chunk.rows[k]}: {exc.detail}: {hint}", k, exc.quantity, exc.detail, exc.value
    )


def _time_unit_hint(median: float, columns: LogColumns, limits: MotionLimits) -> str:
    here = TIME_UNITS[columns.time_unit]
    for unit, size in TIME_UNITS.items():
        if size < here and median * size / here <= limits.sample_interval:
            return f"times in {unit}? give --time-unit {unit} (time_unit={unit!r})"
    return f"is --time-column {columns.t} (the times) right?"


def _plausible_if_cumulative(
    t: FloatArray, data: FloatArray, robot: DiffDrive, columns: LogColumns, limits: MotionLimits
) -> bool:
    """Whether the chunk's wheel columns look like cumulative counts: read so, they move
    plausibly, and one wheel's values mostly run one way (their net change at least half
    their total variation; increments at a steady speed stay level instead)."""
    inc = np.diff(data[:, 1:], axis=0)
    if inc.shape[0] < 2:
        return False
    variation = np.abs(inc).sum(axis=0)
    net = np.abs(data[-1, 1:] - data[0, 1:])
    if not np.any((variation > 0) & (net >= 0.5 * variation)):
        return False
    dl, dr = (inc[:, 0], inc[:, 1])
    if not columns.distances:
        dl, dr = robot.wheel_distances(dl, dr)
    try:
        check_motion(t[1:], dl, dr, robot.wheel_base, limits)
    except ImplausibleInputError:
        return False
    return True


def estimate_rows(path: str | Path) -> int:
    """About how many rows a log has, from its size (24 bytes a row; 0 if it is no file):
    what chooses the engine before the log is read
    (:func:`odokit.core.engine.choose_engine`)."""
    return os.path.getsize(path) // 24 if os.path.isfile(path) else 0


def count_rows(path: str | Path) -> int | None:
    """The data rows of a log as :func:`iter_log_chunks` yields them (the lines after the
    header that are not blank; a gzip log decompressed): a progress bar's total; None
    when the file cannot be read or has a line longer than :data:`MAX_LINE` (the reading
    reports why). Read in blocks of 1 MiB: no line is held whole."""
    try:
        with open_binary(Path(path)) as fh:
            if len(fh.readline(MAX_LINE + 1)) > MAX_LINE:  # the header
                return None
            n, tail = 0, b""
            while block := fh.read(1 << 20):
                lines = (tail + block).split(b"\n")
                tail = lines.pop()
                if len(tail) > MAX_LINE:
                    return None
                n += len(lines) - sum(not ln.strip() for ln in lines)
            n += 1 if tail.strip() else 0
    except (OSError, DataFormatError, *GZIP_ERRORS):
        return None
    return n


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
    path: Path, chunk: Chunk, columns: LogColumns, counts: NDArray[Any], state: _State
) -> tuple[FloatArray, FloatArray]:
    """The increments of cumulative counts (n, 2), checked (module docstring): integer
    counts (int64 or Python ints) differenced exactly, float ones refused beyond 2**53."""
    prev = state.counts
    state.counts = (_scalar(counts[-1, 0]), _scalar(counts[-1, 1]))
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
            p_j = None if prev is None else prev[j]
            inc = _plain_increments(path, chunk, name, c, p_j, not columns.distances)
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


def _plain_increments(
    path: Path, chunk: Chunk, name: str, c: NDArray[Any], prev: float | int | None, ticks: bool
) -> FloatArray:
    """The differences of counts ``c`` after ``prev`` (of the chunk before), exact for
    integers; float counts (not all plain integers) refused beyond 2**53 (ticks lost)."""
    if c.dtype.kind == "f":
        big = np.flatnonzero(np.abs(c) >= 2.0**53)
        if ticks and big.size:
            raise DataFormatError(
                f"{path}: row {chunk.rows[int(big[0])]}: column {name} is beyond 2**53, "
                "where float64 counts lose ticks; write the counts as plain integers"
            )
        out: FloatArray = np.diff(c, prepend=c[:1] if prev is None else prev)
        return out
    first = c[:1] if prev is None else [prev]
    if c.dtype == object or abs(int(first[0])) >= 2**62:
        c = np.array([int(v) for v in c], dtype=object)
        first = np.array([int(first[0])], dtype=object)
    inc: FloatArray = np.diff(c, prepend=first).astype(np.float64)
    return inc


def _scalar(v: Any) -> float | int:
    """A NumPy scalar (or a Python int of an object array) as a Python number."""
    out: float | int = v.item() if isinstance(v, np.generic) else v
    return out

"""Encoder logs: CSV files of wheel ticks or distances, read in chunks.

CSV encoder log (:func:`iter_log_chunks`): a header line, then one row per sample, comma
separated. Columns (names configurable): ``t`` (timestamp, s), and either
``ticks_left, ticks_right`` (tick *increments* since the previous row; cumulative counts
with ``cumulative=True``) or ``d_left, d_right`` (wheel distances in m). Read in chunks,
so a log of any length is processed in bounded memory.

The trajectories computed from them are written by :mod:`odokit.io.trajectories`.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from odokit._deprecated import forward
from odokit._validation import FloatArray
from odokit.io.optiodom import DataFormatError

__all__ = ["LogColumns", "iter_log_chunks"]


@dataclass(frozen=True)
class LogColumns:
    t: str = "t"
    left: str = "ticks_left"
    right: str = "ticks_right"
    distances: bool = False  # the columns hold metres rather than ticks
    cumulative: bool = False  # ticks are counts, not increments


def iter_log_chunks(
    path: str | Path, columns: LogColumns = LogColumns(), chunk_rows: int = 100_000
) -> Iterator[tuple[FloatArray, FloatArray, FloatArray]]:
    """Yield ``(t, left, right)`` chunks of a CSV log (rows of the file, in order)."""
    p = Path(path)
    try:
        fh: TextIO = p.open("r", newline="")
    except OSError as exc:
        raise DataFormatError(f"{p}: cannot read: {exc.strerror}") from exc
    with fh:
        header = fh.readline().strip()
        if not header:
            raise DataFormatError(f"{p}: empty file (expected a header line)")
        names = [h.strip() for h in header.split(",")]
        want = [columns.t, columns.left, columns.right]
        missing = [c for c in want if c not in names]
        if missing:
            raise DataFormatError(
                f"{p}: header lacks column(s) {', '.join(missing)} (has {', '.join(names)})"
            )
        idx = [names.index(c) for c in want]
        row = 1
        prev_counts: FloatArray | None = None
        got = False
        while True:
            lines = fh.readlines(chunk_rows * 32)  # about chunk_rows rows
            if not lines:
                break
            try:
                data = np.loadtxt(io.StringIO("".join(lines)), delimiter=",", usecols=idx, ndmin=2)
            except ValueError as exc:
                raise DataFormatError(f"{p}: rows {row + 1}..{row + len(lines)}: {exc}") from exc
            bad = np.argwhere(~np.isfinite(data))
            if bad.size:
                i, j = bad[0]
                raise DataFormatError(f"{p}: row {row + 1 + i}, column {want[j]} is not finite")
            t, left, right = data[:, 0], data[:, 1], data[:, 2]
            if columns.cumulative:
                counts = np.stack((left, right), axis=-1)
                first = counts[:1] if prev_counts is None else prev_counts
                inc = np.diff(np.concatenate((first, counts)), axis=0)
                prev_counts = counts[-1:]
                left, right = inc[:, 0], inc[:, 1]
            row += len(lines)
            got = True
            yield t, left, right
        if not got:
            raise DataFormatError(f"{p}: no data rows")


# 0.1 had the writer here
__getattr__ = forward(__name__, {"TrajectoryWriter": "odokit.io.trajectories"})

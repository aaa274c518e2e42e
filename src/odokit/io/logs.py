"""Encoder logs in, trajectories with covariance out.

CSV encoder log (:func:`iter_log_chunks`): a header line, then one row per sample, comma
separated. Columns (names configurable): ``t`` (timestamp, s), and either
``ticks_left, ticks_right`` (tick *increments* since the previous row; cumulative counts
with ``cumulative=True``) or ``d_left, d_right`` (wheel distances in m). Read in chunks,
so a log of any length is processed in bounded memory.

Outputs (:class:`TrajectoryWriter`), chosen by the file's extension:

* ``.csv``: ``t,x,y,theta,cov_xx,cov_xy,cov_xt,cov_yy,cov_yt,cov_tt`` (world frame, m,
  rad; theta accumulated);
* ``.npz``: arrays ``t`` (N,), ``poses`` (N, 3), ``covs`` (N, 3, 3);
* ``.tum``: the TUM trajectory format that evo reads, ``timestamp tx ty tz qx qy qz qw``.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from odokit._validation import FloatArray
from odokit.errors import OdokitInputError
from odokit.io.optiodom import DataFormatError

__all__ = ["LogColumns", "TrajectoryWriter", "iter_log_chunks"]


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


@dataclass
class TrajectoryWriter:
    """Writes ``(t, poses, covs)`` chunks to ``.csv``, ``.npz`` or ``.tum``."""

    path: Path
    force: bool = False
    _fh: TextIO | None = field(default=None, init=False, repr=False)
    _parts: list[tuple[FloatArray, FloatArray, FloatArray]] = field(
        default_factory=list, init=False, repr=False
    )

    def __post_init__(self) -> None:
        self.path = Path(self.path)
        self.kind = self.path.suffix.lower()
        if self.kind not in (".csv", ".npz", ".tum"):
            raise OdokitInputError(
                f"{self.path}: unknown output format {self.kind!r} (expected .csv, .npz, .tum)"
            )
        if self.path.exists() and not self.force:
            raise OdokitInputError(f"{self.path} exists; pass --force to overwrite it")

    def write(self, t: FloatArray, poses: FloatArray, covs: FloatArray) -> None:
        if self.kind == ".npz":
            self._parts.append((t.copy(), poses.copy(), np.ascontiguousarray(covs)))
            return
        if self._fh is None:
            self._fh = self.path.open("w", newline="")
            if self.kind == ".csv":
                self._fh.write("t,x,y,theta,cov_xx,cov_xy,cov_xt,cov_yy,cov_yt,cov_tt\n")
        if self.kind == ".csv":
            iu = ([0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2])
            table = np.column_stack((t, poses, covs[:, iu[0], iu[1]]))
            np.savetxt(self._fh, table, delimiter=",", fmt="%.17g")
        else:  # TUM: quaternion of a yaw rotation
            half = 0.5 * poses[:, 2]
            z = np.zeros_like(half)
            table = np.column_stack(
                (t, poses[:, 0], poses[:, 1], z, z, z, np.sin(half), np.cos(half))
            )
            np.savetxt(self._fh, table, delimiter=" ", fmt="%.17g")

    def close(self) -> None:
        if self.kind == ".npz":
            t = np.concatenate([p[0] for p in self._parts]) if self._parts else np.zeros(0)
            poses = np.concatenate([p[1] for p in self._parts]) if self._parts else np.zeros((0, 3))
            covs = (
                np.concatenate([p[2] for p in self._parts]) if self._parts else np.zeros((0, 3, 3))
            )
            np.savez(self.path, t=t, poses=poses, covs=covs)
        elif self._fh is not None:
            self._fh.close()

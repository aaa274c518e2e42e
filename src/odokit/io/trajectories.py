"""Trajectories with covariance out, chosen by the file's extension.

* ``.csv``: ``t,x,y,theta,cov_xx,cov_xy,cov_xt,cov_yy,cov_yt,cov_tt`` (world frame, m,
  rad; theta accumulated);
* ``.npz``: arrays ``t`` (N,), ``poses`` (N, 3), ``covs`` (N, 3, 3);
* ``.tum``: the TUM trajectory format that evo reads, ``timestamp tx ty tz qx qy qz qw``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from odokit._validation import FloatArray
from odokit.errors import OdokitInputError

__all__ = ["TrajectoryWriter"]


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

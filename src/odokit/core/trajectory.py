"""Trajectories for the error engine: samples of constant-curvature motion with their poses.

Units as in :mod:`odokit.core.kelly.propagation`: distance m, heading rad (accumulated),
time s; poses world frame, shape (N + 1, 3).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from odokit.core.checks import (
    FloatArray,
    as_finite,
    as_pose,
    as_positive_scalar,
    as_wheel_log,
    finite_result,
    overflow_guard,
)
from odokit.core.kinematics import check_headings, integrate_unchecked
from odokit.errors import OdokitInputError

__all__ = ["Trajectory"]


@dataclass(frozen=True)
class Trajectory:
    """Samples of constant-curvature motion and their poses.

    Attributes
    ----------
    poses : ndarray, shape (N + 1, 3)
    ds, dtheta : ndarray, shape (N,)
        Arc length and turn of each sample.
    dt : ndarray, shape (N,) or None
        Duration of each sample, s (needed by time-based sources).
    d_left, d_right : ndarray, shape (N,) or None
        Wheel distances, when the trajectory comes from wheels.
    wheel_base : float or None
    """

    poses: FloatArray
    ds: FloatArray
    dtheta: FloatArray
    dt: FloatArray | None = None
    d_left: FloatArray | None = field(default=None, repr=False)
    d_right: FloatArray | None = field(default=None, repr=False)
    wheel_base: float | None = None

    @property
    def n(self) -> int:
        return int(self.ds.shape[0])

    @classmethod
    def from_wheels(
        cls,
        d_left: ArrayLike,
        d_right: ArrayLike,
        wheel_base: float,
        pose0: ArrayLike = (0.0, 0.0, 0.0),
        *,
        dt: ArrayLike | None = None,
        speed: float | None = None,
    ) -> Trajectory:
        """From per-sample wheel distances; durations from ``dt`` or a constant ``speed``."""
        dl, dr = as_wheel_log(d_left, d_right)
        b = as_positive_scalar(wheel_base, "wheel_base")
        p0 = as_pose(pose0)
        names = "`pose0`, `d_left`, `d_right` and `wheel_base`"
        with overflow_guard():  # the turn (d_right - d_left) / wheel_base, the poses
            ds, dth = 0.5 * (dl + dr), (dr - dl) / b
            p = integrate_unchecked(dl, dr, b, p0)
        finite_result(ds, "distance", "`d_left` and `d_right`")
        check_headings(dth, p[:, 2], names)
        finite_result(p, "pose", names)
        return cls(p, ds, dth, _durations(ds, dt, speed), dl, dr, b)

    @classmethod
    def from_increments(
        cls,
        ds: ArrayLike,
        dtheta: ArrayLike,
        pose0: ArrayLike = (0.0, 0.0, 0.0),
        *,
        dt: ArrayLike | None = None,
        speed: float | None = None,
    ) -> Trajectory:
        """From per-sample distances and heading changes (any odometry, e.g. a gyro)."""
        d = as_finite(ds, "ds", ndim=1)
        t = as_finite(dtheta, "dtheta", ndim=1)
        if d.shape != t.shape:
            raise OdokitInputError(
                f"Expected `ds` and `dtheta` to have the same length, got {d.shape[0]} and "
                f"{t.shape[0]}"
            )
        p0 = as_pose(pose0)
        # an arc of length ds and turn dtheta is the wheel move ds -/+ dtheta B / 2 (B = 1)
        with overflow_guard():
            p = integrate_unchecked(d - 0.5 * t, d + 0.5 * t, 1.0, p0)
        check_headings(t, p[:, 2], "`pose0` and `dtheta`")
        finite_result(p, "pose", "`pose0`, `ds` and `dtheta`")
        return cls(p, d, t, _durations(d, dt, speed))

    def durations(self, who: str) -> FloatArray:
        if self.dt is None:
            raise OdokitInputError(
                f"{who} is a time-based error source: give the trajectory `dt` (sample "
                "durations) or a constant `speed`"
            )
        return self.dt


def _durations(ds: FloatArray, dt: ArrayLike | None, speed: float | None) -> FloatArray | None:
    if dt is not None and speed is not None:
        raise OdokitInputError("Give either `dt` or `speed`, not both")
    if speed is not None:
        v = as_positive_scalar(speed, "speed")
        with overflow_guard():
            dur = np.abs(ds) / v
        return finite_result(dur, "sample duration", "`d_left`, `d_right` (or `ds`) and `speed`")
    if dt is None:
        return None
    d = as_finite(dt, "dt")
    d = np.broadcast_to(d, ds.shape).astype(np.float64) if d.ndim == 0 else d
    if d.shape != ds.shape:
        raise OdokitInputError(f"Expected `dt` to have shape {ds.shape}, got {d.shape}")
    if np.any(d < 0.0):
        raise OdokitInputError("Expected `dt` to be >= 0 (sample durations, s)")
    return d

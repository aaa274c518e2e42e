"""An extended Kalman filter that predicts with odokit's odometry and corrects with fixes.

Prediction: the exact arc of each sample and its first-order covariance
(``P <- Phi P Phi^T + U``, Chong & Kleeman eq. 23, as :func:`odokit.dead_reckon`).
Correction: an absolute fix of the full pose (``z = [x, y, theta]``, ``H = I``) or of the
position only (``H = [I 0]``), each with its own covariance; the heading innovation is
wrapped to ``(-pi, pi]``; the Joseph form keeps the covariance symmetric positive
semi-definite.

A fix whose time is not a finite real number, whose covariance is not positive definite
or of the wrong shape, or which is older than the filter's state raises
:class:`OdokitInputError` and leaves the filter unchanged. Fixes need not fall on the
times of the encoder readings: :meth:`PoseEKF.correct` holds a fix newer than the state
until the reading that reaches its time arrives; that reading's arc is then split at the
fix time in proportion to the time (exact for wheels turning at constant rates during the
sample, the model of every sample), predicted to the fix, corrected, and predicted on.
A fix within ``1e-12`` relative of the state's time counts as at it (timestamps computed
as ``0.05 * i`` differ from ``5.0`` in the last bits).

:func:`run_with_fixes` runs a whole log with fixes at given samples, vectorized between
fixes, with either odokit's covariance or a constant diagonal process noise per second
(what ROS drivers publish), for the consistency study of :mod:`odokit.studies.consistency`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from odokit._validation import (
    FloatArray,
    as_cov,
    as_finite,
    as_pose,
    finite_result,
    named,
    overflow_guard,
)
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.engine import accumulate_covariance
from odokit.core.error_model import WheelNoise
from odokit.core.kinematics import integrate
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

__all__ = ["FilterRun", "Fix", "PoseEKF", "run_with_fixes"]


@dataclass(frozen=True)
class Fix:
    """An absolute measurement: ``z`` shape (3,) (pose) or (2,) (position), ``cov`` to match."""

    t: float
    z: FloatArray
    cov: FloatArray

    def __post_init__(self) -> None:
        t = self.t
        if (
            isinstance(t, bool | np.bool_)
            or not isinstance(t, int | float | np.integer | np.floating)
            or not math.isfinite(float(t))
        ):
            raise OdokitInputError(f"Expected the fix time `t` to be a finite number, got {t!r}")
        object.__setattr__(self, "t", float(t))
        z = as_finite(self.z, "fix z")
        c = as_finite(self.cov, "fix cov")
        if z.shape not in ((2,), (3,)) or c.shape != (z.size, z.size):
            raise OdokitInputError(
                f"Expected a fix z of shape (3,) or (2,) with cov ({z.size}, {z.size}), got "
                f"{z.shape} and {c.shape}"
            )
        if not np.allclose(c, c.T, rtol=1e-12, atol=0):
            raise OdokitInputError("Expected the fix covariance to be symmetric")
        if np.linalg.eigvalsh(0.5 * (c + c.T)).min() <= 0:
            raise OdokitInputError("Expected the fix covariance to be positive definite")
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "cov", 0.5 * (c + c.T))


def _correct(x: FloatArray, p: FloatArray, fix: Fix) -> tuple[FloatArray, FloatArray]:
    m = fix.z.size
    h = np.eye(3)[:m]
    y = fix.z - x[:m]
    if m == 3:
        y[2] = math.remainder(y[2], 2 * math.pi)
    s = h @ p @ h.T + fix.cov
    k = p @ h.T @ np.linalg.inv(s)
    a = np.eye(3) - k @ h
    p_new = a @ p @ a.T + k @ fix.cov @ k.T  # Joseph form
    return x + k @ y, _clip_rounding(0.5 * (p_new + p_new.T))


def _clip_rounding(p: FloatArray) -> FloatArray:
    """The Joseph form is PSD in exact arithmetic; rounding leaves eigenvalues of a few ulp
    of the *prior's* norm below zero, which can be far more than ulps of the (much smaller)
    corrected covariance, e.g. a rank-one prior corrected by a precise fix. Those are set to
    zero (the nearest PSD matrix), so the filter never refuses a covariance it made."""
    lam, vec = np.linalg.eigh(p)
    if lam[0] >= 0.0:
        return p
    out: FloatArray = (vec * np.clip(lam, 0.0, None)) @ vec.T
    return 0.5 * (out + out.T)


class PoseEKF:
    """Online EKF: ``update`` with encoder counts (an :class:`OdometryEstimator` inside),
    ``correct`` with fixes.

    >>> f = PoseEKF(DiffDrive(0.2, 0.084, 0.084, 2796.8), WheelNoise(1e-3, 1e-3))
    >>> f.update(0.0, 0, 0); f.update(0.1, 500, 500)
    >>> f.correct(Fix(0.1, np.array([0.05, 0.0]), np.eye(2) * 1e-4))
    >>> f.pose.shape, f.cov.shape
    ((3,), (3, 3))
    """

    def __init__(
        self,
        robot: DiffDrive,
        noise: WheelNoise,
        *,
        pose0: ArrayLike = (0, 0, 0),
        cov0: ArrayLike | None = None,
        counter_bits: int | None = None,
    ) -> None:
        self.odo = OdometryEstimator(
            robot, noise, counter_bits=counter_bits, pose0=pose0, cov0=cov0
        )
        self._t: float | None = None
        self._pending: list[Fix] = []

    @property
    def pending(self) -> tuple[Fix, ...]:
        """Fixes newer than the state, waiting for the reading that reaches their time."""
        return tuple(self._pending)

    @property
    def pose(self) -> FloatArray:
        return self.odo.pose

    @property
    def cov(self) -> FloatArray:
        return self.odo.cov

    def update(self, t: float, left_count: int, right_count: int) -> None:
        """One encoder reading (:meth:`OdometryEstimator.update`); the fixes held for times
        up to ``t`` are applied on the way, each at its own time (module docstring)."""
        x0, p0, t0 = self.odo.pose, self.odo.cov, self._t
        self.odo.update(t, left_count, right_count)  # checks; raises with nothing changed
        self._t = float(t)
        due = [f for f in self._pending if f.t <= self._t or same_time(f.t, self._t)]
        if not due:
            return
        self._pending = self._pending[len(due) :]
        inside = [f for f in due if not same_time(f.t, self._t)]
        if inside and t0 is not None:
            self._split(x0, p0, t0, inside)
        for f in due[len(inside) :]:
            self._apply(f)

    def _split(self, x0: FloatArray, p0: FloatArray, t0: float, fixes: list[Fix]) -> None:
        """Redo the last reading's arc in pieces ending at each fix time (proportional)."""
        dt = self._t - t0  # type: ignore[operator]
        b = self.odo.robot.wheel_base
        v, w = self.odo.twist  # over the whole reading: its wheel distances back
        ds, dth = v * dt, w * dt
        dl, dr = ds - 0.5 * b * dth, ds + 0.5 * b * dth
        self.odo.reset(x0, p0)  # the counters' reference stays at the new reading
        done = 0.0
        for f in fixes:
            frac = min(max((f.t - t0) / dt, done), 1.0)
            if frac > done:
                self.odo.update_distances(
                    (frac - done) * dt, (frac - done) * dl, (frac - done) * dr
                )
            self._apply(f)
            done = frac
        if done < 1.0:
            rest = 1.0 - done
            self.odo.update_distances(rest * dt, rest * dl, rest * dr)

    def correct(self, fix: Fix) -> None:
        """Apply a fix now if it is at the state's time (or before the first reading),
        hold it if it is newer (applied by :meth:`update` at its time), refuse it if it is
        older."""
        if not isinstance(fix, Fix):
            raise OdokitInputError(f"Expected `fix` to be a Fix, got {type(fix).__name__}")
        if self._t is None or same_time(fix.t, self._t):
            self._apply(fix)
        elif fix.t < self._t:
            raise OdokitInputError(
                f"fix at t = {fix.t} is older than the filter's state (t = {self._t})"
            )
        else:
            k = sum(1 for f in self._pending if f.t <= fix.t)  # stable: equal times in order
            self._pending.insert(k, fix)

    def _apply(self, fix: Fix) -> None:
        with overflow_guard():
            x, p = _correct(self.odo.pose, self.odo.cov, fix)
        names = named("fix z", "fix cov")
        self.odo.reset(finite_result(x, "pose", names), finite_result(p, "covariance", names))


def same_time(a: float, b: float) -> bool:
    """Whether two times are equal to ``1e-12`` relative (a fix at a reading's time)."""
    return abs(a - b) <= 1e-12 * max(abs(a), abs(b))


class FilterRun(NamedTuple):
    """The filter's poses and covariances over a log (unpacks as ``poses, covs``).

    ``poses`` shape (N + 1, 3) and ``covs`` shape (N + 1, 3, 3): the prediction before the
    first sample and after each sample, before any fixes applied there.
    """

    poses: FloatArray
    covs: FloatArray


def _segment(
    dl: FloatArray,
    dr: FloatArray,
    dt: FloatArray,
    robot: DiffDrive,
    x: FloatArray,
    p: FloatArray,
    noise: WheelNoise | None,
    constant_q: tuple[float, float] | None,
) -> tuple[FloatArray, FloatArray]:
    """Prediction over samples between fixes: the wheel model or a constant diagonal."""
    if noise is not None:
        r = dead_reckon(dl, dr, robot, pose0=x, cov0=p, noise=noise, engine="numpy")
        return r.poses, r.covs
    poses = integrate(dl, dr, robot.wheel_base, x)
    qp, qt = constant_q  # type: ignore[misc]
    z = np.zeros_like(dt)
    u = np.array((qp * dt, z, z, qp * dt, z, qt * dt))
    return poses, accumulate_covariance(poses, u, p)


def run_with_fixes(
    dl: FloatArray,
    dr: FloatArray,
    dt: FloatArray,
    robot: DiffDrive,
    fixes: Sequence[tuple[int, Fix]],
    *,
    noise: WheelNoise | None = None,
    constant_q: tuple[float, float] | None = None,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
) -> FilterRun:
    """The EKF over a log, fixes applied after the samples given.

    ``fixes`` holds ``(k, fix)`` pairs: ``fix`` is applied after sample ``k`` (0 <= k <= N;
    0 is before the first sample). Several fixes at one sample are applied one after the
    other, in the order given. Process noise: odokit's wheel model (``noise``) or a
    constant diagonal ``(q_position, q_heading)`` per second (``constant_q``).
    """
    if (noise is None) == (constant_q is None):
        raise OdokitInputError("give exactly one of `noise` and `constant_q`")
    n = dl.shape[0]
    at: dict[int, list[Fix]] = {}
    for k, fix in sorted(fixes, key=lambda kf: kf[0]):  # stable: same-sample order kept
        if not 0 <= k <= n:
            raise OdokitInputError(f"Expected every fix's sample index in [0, {n}], got {k}")
        at.setdefault(k, []).append(fix)
    poses = np.empty((n + 1, 3))
    covs = np.empty((n + 1, 3, 3))
    x, p = as_pose(pose0).copy(), as_cov(cov0)
    poses[0], covs[0] = x, p
    start = 0
    for stop in sorted(set(at) | {n}):
        if stop > start:
            sp, sc = _segment(
                dl[start:stop], dr[start:stop], dt[start:stop], robot, x, p, noise, constant_q
            )
            poses[start + 1 : stop + 1] = sp[1:]
            covs[start + 1 : stop + 1] = sc[1:]
            x, p = sp[-1].copy(), np.array(sc[-1])
        for fix in at.get(stop, []):
            x, p = _correct(x, p, fix)
        start = stop
    return FilterRun(poses, covs)

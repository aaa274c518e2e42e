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

from odokit.core._noise_args import RobotNoise, body_covariance, noise_model
from odokit.core._scalar import (
    Pose,
    Six,
    correct_pose,
    correct_reference,
    matrix,
    six_of,
    valid_fix_floats,
)
from odokit.core.checks import (
    FloatArray,
    as_cov,
    as_finite,
    as_pose,
    finite_result,
    named,
    overflow_guard,
)
from odokit.core.chong_kleeman import COV_GROWTH, WHEEL_NAMES
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.engine import accumulate_covariance, history_in_chunks
from odokit.core.kinematics import integrate
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

__all__ = ["FilterRun", "Fix", "LogFilter", "PoseEKF", "run_with_fixes"]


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
        sym = valid_fix_floats(self.z, self.cov)  # most fixes: the checks below, on floats
        if sym is None:
            self._checks()
        else:
            object.__setattr__(self, "cov", np.array(sym))

    def _checks(self) -> None:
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


_ZEROS = np.broadcast_to(0.0, (3, 3))  # read-only: no quantization in the filter


class _Odometry(OdometryEstimator):
    """The estimator inside :class:`PoseEKF`, with its state read and set as floats (what
    :meth:`OdometryEstimator.reset` does, without the checks and arrays of a reset from
    outside: the filter's own covariances are symmetric and PSD by construction)."""

    def state(self) -> tuple[Pose, Six]:
        return self._pose, self._acc

    def set_state(self, pose: Pose, cov: Six) -> None:
        self._pose, self._acc = pose, cov
        self._cur = _ZEROS
        self._w_prev = None
        self._twist = (0.0, 0.0)
        self._twist_cov = (0.0, 0.0, 0.0)


class PoseEKF:
    """Online EKF: ``update`` with encoder counts (an :class:`OdometryEstimator` inside),
    ``correct`` with fixes; ``noise`` a WheelNoise, a SlipNoise or their sum.

    >>> from odokit.core.error_model import SlipNoise, WheelNoise
    >>> noise = WheelNoise(1e-3, 1e-3) + SlipNoise(turn_heading=0.01)  # SlipNoise optional
    >>> f = PoseEKF(DiffDrive(0.2, 0.084, 0.084, 2796.8), noise)
    >>> f.update(0.0, 0, 0); f.update(0.1, 500, 500)
    >>> f.correct(Fix(0.1, np.array([0.05, 0.0]), np.eye(2) * 1e-4))
    >>> f.pose.shape, f.cov.shape
    ((3,), (3, 3))
    """

    def __init__(
        self,
        robot: DiffDrive,
        noise: RobotNoise,
        *,
        pose0: ArrayLike = (0, 0, 0),
        cov0: ArrayLike | None = None,
        counter_bits: int | None = None,
    ) -> None:
        self.odo = _Odometry(robot, noise, counter_bits=counter_bits, pose0=pose0, cov0=cov0)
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
        if not self._pending:  # the common case: the estimator's update, nothing else
            self.odo.update(t, left_count, right_count)
            self._t = float(t)
            return
        (x0, p0), t0 = self.odo.state(), self._t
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

    def _split(self, x0: Pose, p0: Six, t0: float, fixes: list[Fix]) -> None:
        """Redo the last reading's arc in pieces ending at each fix time (proportional)."""
        dt = self._t - t0  # type: ignore[operator]
        b = self.odo.robot.wheel_base
        v, w = self.odo.twist  # over the whole reading: its wheel distances back
        ds, dth = v * dt, w * dt
        dl, dr = ds - 0.5 * b * dth, ds + 0.5 * b * dth
        self.odo.set_state(x0, p0)  # the counters' reference stays at the new reading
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
        self.odo.set_state(*correct_pose(*self.odo.state(), fix.z, fix.cov))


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
    noise: RobotNoise,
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
    noise: RobotNoise = None,
    constant_q: tuple[float, float] | None = None,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
) -> FilterRun:
    """The EKF over a log, fixes applied after the samples given.

    ``fixes`` holds ``(k, fix)`` pairs: ``fix`` is applied after sample ``k`` (0 <= k <= N;
    0 is before the first sample). Several fixes at one sample are applied one after the
    other, in the order given. Process noise: odokit's wheel model (``noise``: WheelNoise,
    SlipNoise or their sum, as :func:`odokit.dead_reckon`) or a constant diagonal
    ``(q_position, q_heading)`` per second (``constant_q``).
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
            x, p = correct_reference(x, p, fix.z, fix.cov)
        start = stop
    return FilterRun(poses, covs)


class LogFilter:
    """The EKF over a log read in chunks (what ``odokit filter`` runs), vectorized between
    fixes: each stretch between two fixes is dead-reckoned in one call of the chunked
    engine (:func:`odokit.core.engine.history_in_chunks`), the fix applied, and so on.
    The same results as :class:`PoseEKF` fed row by row (to rounding, tested): a fix
    between two rows is applied at its time (that row's arc split there in proportion to
    the time), one within ``1e-12`` of a row's time after that row.

    ``t_ref``: the time of the start pose (the first row's cycle starts there; the fixes
    at or before it are applied to it). :meth:`run` takes each chunk
    ``(t, d_left, d_right)`` in turn and returns ``(poses, covs, predicted_poses,
    predicted_covs)`` at its rows, after and before the fixes at each row's time;
    :attr:`applied` counts the fixes applied so far.
    """

    def __init__(
        self,
        robot: DiffDrive,
        noise: RobotNoise,
        fixes: Sequence[Fix],
        t_ref: float,
        *,
        pose0: ArrayLike = (0.0, 0.0, 0.0),
        cov0: ArrayLike | None = None,
    ) -> None:
        b, kl, kr, slip = noise_model(robot, 0.0, 0.0, noise)  # WheelNoise + SlipNoise
        self._b, self._body = b, body_covariance(kl, kr, b, slip)
        self._fixes = sorted(fixes, key=lambda f: f.t)  # stable: equal times in order
        x = as_pose(pose0).tolist()
        self._x: Pose = (x[0], x[1], x[2])
        c = as_cov(cov0)
        self._p: Six = (c[0, 0], c[0, 1], c[0, 2], c[1, 1], c[1, 2], c[2, 2])
        self._t = float(t_ref)
        self.applied = 0
        self._row, self._done, self._last = 0, 0.0, -1  # cursor; last row recorded
        while self._due(self._t):
            self._fix()

    def _due(self, t: float) -> bool:
        f = self._fixes[self.applied] if self.applied < len(self._fixes) else None
        return f is not None and (f.t <= t or same_time(f.t, t))

    def _fix(self) -> None:
        f = self._fixes[self.applied]
        self._x, self._p = correct_pose(self._x, self._p, f.z, f.cov)
        self.applied += 1

    def run(
        self, t: FloatArray, dl: FloatArray, dr: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        n = t.shape[0]
        out = (np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)))
        self._row, self._done, self._last = 0, 0.0, -1
        while self._due(float(t[-1])):
            ft = self._fixes[self.applied].t
            i = int(np.searchsorted(t, ft))  # the first row at or after the fix
            if i > 0 and same_time(ft, float(t[i - 1])):
                i -= 1  # just after a row's time: at it
            if i < n and same_time(ft, float(t[i])):
                self._advance(dl, dr, i, 1.0, out)
                self._record(i, out)
                self._fix()
                out[0][i], out[1][i] = self._x, matrix(self._p)
                continue
            t0 = float(t[i - 1]) if i else self._t
            done = self._done if self._row == i else 0.0
            self._advance(dl, dr, i, min(max((ft - t0) / (float(t[i]) - t0), done), 1.0), out)
            self._fix()
        self._advance(dl, dr, n - 1, 1.0, out)
        self._record(n - 1, out)
        self._t = float(t[-1])
        return out

    def _record(self, i: int, out: tuple[FloatArray, ...]) -> None:
        """Row ``i``'s state (before the fixes at its time), once."""
        if self._last < i:
            out[0][i] = out[2][i] = self._x
            out[1][i] = out[3][i] = matrix(self._p)
            self._last = i

    def _advance(
        self, dl: FloatArray, dr: FloatArray, r1: int, f1: float, out: tuple[FloatArray, ...]
    ) -> None:
        """Predict from the cursor (row, fraction done) to row ``r1``, fraction ``f1``; the
        rows completed on the way recorded."""
        r0, f0 = self._row, self._done
        if f0 == 1.0:
            if r1 == r0:
                return
            self._record(r0, out)
            r0, f0 = r0 + 1, 0.0
        self._row, self._done = r1, f1
        if r1 == r0:
            if f1 <= f0:
                return
            left, right = dl[r0 : r0 + 1] * (f1 - f0), dr[r0 : r0 + 1] * (f1 - f0)
        else:
            w = np.ones(r1 - r0 + 1)
            w[0], w[-1] = 1.0 - f0, f1
            left, right = dl[r0 : r1 + 1] * w, dr[r0 : r1 + 1] * w
        b = self._b
        with overflow_guard():
            poses, covs = history_in_chunks(
                left, right, b, np.array(self._x), matrix(self._p), self._body
            )
        finite_result(poses[-1], "pose", "`pose0`, `d_left`, `d_right` and `wheel_base`")
        finite_result(covs[-1], "covariance", named(*WHEEL_NAMES, "cov0"), COV_GROWTH)
        done = r1 - r0  # rows r0 .. r1 - 1 completed: the first `done` samples
        out[0][r0:r1] = out[2][r0:r1] = poses[1 : done + 1]
        out[1][r0:r1] = out[3][r0:r1] = covs[1 : done + 1]
        self._last = max(self._last, r1 - 1)
        x = poses[-1].tolist()
        self._x, self._p = (x[0], x[1], x[2]), six_of(covs[-1])

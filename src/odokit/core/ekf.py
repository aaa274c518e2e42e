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

The start, the gate and the counts (``docs/filters.md``). ``cov0=UNKNOWN`` is the
diffuse prior, ``diag(1e30 m^2, 1e30 m^2, pi^2)``: the first fix sets the pose (at the
start itself exactly its ``z`` and ``R``; a position fix leaves the heading at pi^2).
``cov0=None`` is a start known exactly (zero covariance) unless a fix falls at or before
the end of the first sample, which then finds the start unknown and initialises the
filter. ``gate=p`` rejects a fix whose innovation's NIS exceeds the ``p`` quantile of
chi-square with its dof (``odokit filter``: :data:`DEFAULT_GATE`; the library: no gate
unless asked). :class:`FixCounts`: applied (a gain that changed the state), rejected,
of no effect (a variance of 1e308, a start known exactly), outside the log's span.

:func:`run_with_fixes` runs a whole log with fixes at given samples, vectorized between
fixes, with either odokit's covariance or a constant diagonal process noise per second
(what ROS drivers publish), for the consistency study of :mod:`odokit.studies.consistency`.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from odokit.core._batch_filter import FilterRun, run_with_fixes
from odokit.core._fix_update import (
    APPLIED,
    DEFAULT_GATE,
    UNKNOWN,
    UNKNOWN_HEADING_VARIANCE,
    UNKNOWN_POSITION_VARIANCE,
    UNKNOWN_SIX,
    Fix,
    FixCounts,
    as_robot,
    as_time,
    gate_limits,
    innovation_nis,
    position_unknown,
    same_time,
    start_cov,
    unknown_cov,
    update_with_fix,
)
from odokit.core._noise_args import RobotNoise, body_covariance, noise_model
from odokit.core._scalar import Pose, Six, matrix, six_of
from odokit.core.checks import (
    FloatArray,
    as_finite,
    as_pose,
    as_wheel_log,
    finite_result,
    named,
    overflow_guard,
)
from odokit.core.chong_kleeman import COV_GROWTH, WHEEL_NAMES
from odokit.core.engine import history_in_chunks
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

__all__ = [
    "DEFAULT_GATE",
    "UNKNOWN",
    "UNKNOWN_HEADING_VARIANCE",
    "UNKNOWN_POSITION_VARIANCE",
    "FilterRun",
    "Fix",
    "FixCounts",
    "LogFilter",
    "PoseEKF",
    "gate_limits",
    "innovation_nis",
    "position_unknown",
    "run_with_fixes",
    "same_time",
    "unknown_cov",
]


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

    ``cov0``: the start's covariance; :data:`UNKNOWN` for the diffuse prior; None (not
    given): known exactly (zero covariance) unless a fix falls in the first sample (at or
    before the second reading), which then finds the start unknown and sets the pose (the
    start rule, module docstring). ``gate``: reject a fix whose NIS exceeds this
    chi-square quantile (None: no gate). :attr:`counts` says what became of the fixes.

    >>> from odokit.core.error_model import SlipNoise, WheelNoise
    >>> noise = WheelNoise(1e-3, 1e-3) + SlipNoise(turn_heading=0.01)  # SlipNoise optional
    >>> f = PoseEKF(DiffDrive(0.2, 0.084, 0.084, 2796.8), noise)
    >>> f.update(0.0, 0, 0); f.update(0.1, 500, 500)
    >>> f.correct(Fix(0.1, np.array([0.05, 0.0]), np.eye(2) * 1e-4))
    >>> f.pose.shape, f.cov.shape, f.counts.applied
    ((3,), (3, 3), 1)
    """

    def __init__(
        self,
        robot: DiffDrive,
        noise: RobotNoise,
        *,
        pose0: ArrayLike = (0, 0, 0),
        cov0: ArrayLike | str | None = None,
        counter_bits: int | None = None,
        gate: float | None = None,
    ) -> None:
        six, given = start_cov(cov0)
        self.odo = _Odometry(as_robot(robot), noise, counter_bits=counter_bits, pose0=pose0)
        self.odo.set_state(self.odo.state()[0], six)
        self._limits = gate_limits(gate)
        self._t: float | None = None
        self._pending: list[Fix] = []
        self.counts = FixCounts()
        # the start rule: "start" (no sample yet), "first" (the first sample just ended),
        # None (decided: cov0 given, or a fix seen, or a second sample)
        self._open: str | None = None if given else "start"
        self._first: tuple[Pose, float] = (self.odo.state()[0], 0.0)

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
        if not self._pending and self._open is None:  # the common case: the estimator's
            self.odo.update(t, left_count, right_count)
            self._t = float(t)
            return
        (x0, p0), t0 = self.odo.state(), self._t
        self.odo.update(t, left_count, right_count)  # checks; raises with nothing changed
        self._t = float(t)
        if t0 is None:  # the first reading: the counters' reference, no sample
            return
        if self._open == "start":
            self._open, self._first = "first", (x0, t0)
        elif self._open == "first":
            self._open = None  # a second sample without a fix: the start stays known
        due = [f for f in self._pending if f.t <= self._t or same_time(f.t, self._t)]
        if not due:
            return
        self._pending = self._pending[len(due) :]
        inside = [f for f in due if not same_time(f.t, self._t)]
        if self._open == "first":  # a fix in the first sample: the start was unknown
            p0, self._open = UNKNOWN_SIX, None
            if not inside:
                self._split(x0, p0, t0, [])
        if inside:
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
        older. A fix at the start (the start rule) first makes the start unknown."""
        if not isinstance(fix, Fix):
            raise OdokitInputError(f"Expected `fix` to be a Fix, got {type(fix).__name__}")
        if self._t is None or same_time(fix.t, self._t):
            if self._open == "start":
                self.odo.set_state(self.odo.state()[0], UNKNOWN_SIX)
            elif self._open == "first":  # redo the first sample from the unknown start
                self._split(*self._first[:1], UNKNOWN_SIX, self._first[1], [])
            self._open = None
            self._apply(fix)
        elif fix.t < self._t:
            raise OdokitInputError(
                f"fix at t = {fix.t} is older than the filter's state (t = {self._t})"
            )
        else:
            k = sum(1 for f in self._pending if f.t <= fix.t)  # stable: equal times in order
            self._pending.insert(k, fix)

    def _apply(self, fix: Fix) -> None:
        x, p, outcome = update_with_fix(*self.odo.state(), fix, self._limits)
        if outcome == APPLIED:
            self.odo.set_state(x, p)
        self.counts.count(outcome)


class LogFilter:
    """The EKF over a log read in chunks (what ``odokit filter`` runs), vectorized between
    fixes: each stretch between two fixes is dead-reckoned in one call of the chunked
    engine (:func:`odokit.core.engine.history_in_chunks`), the fix applied, and so on.
    The same results as :class:`PoseEKF` fed row by row (to rounding, tested): a fix
    between two rows is applied at its time (that row's arc split there in proportion to
    the time), one within ``1e-12`` of a row's time after that row.

    ``t_ref``: the time of the start pose (the first row's cycle starts there; the fixes
    at it are applied to it, those before it are outside the log and not applied).
    ``cov0``, ``gate``: as :class:`PoseEKF` (None: zero covariance unless a fix is at or
    before the first row's time, which then sets the pose from the unknown start).
    :meth:`run` takes each chunk ``(t, d_left, d_right)`` in turn and returns ``(poses,
    covs, predicted_poses, predicted_covs)`` at its rows, after and before the fixes at
    each row's time; :attr:`counts` says what became of the fixes so far (``outside``:
    before ``t_ref``, or after the last row run so far), :attr:`applied` how many were
    applied.
    """

    def __init__(
        self,
        robot: DiffDrive,
        noise: RobotNoise,
        fixes: Sequence[Fix],
        t_ref: float,
        *,
        pose0: ArrayLike = (0.0, 0.0, 0.0),
        cov0: ArrayLike | str | None = None,
        gate: float | None = None,
    ) -> None:
        b, kl, kr, slip = noise_model(as_robot(robot), 0.0, 0.0, noise)  # WheelNoise + SlipNoise
        self._b, self._body = b, body_covariance(kl, kr, b, slip)
        if isinstance(fixes, Fix | str | bytes) or not isinstance(fixes, Iterable):
            raise OdokitInputError(
                f"Expected `fixes` to be a sequence of Fix, got {type(fixes).__name__}"
            )
        given = list(fixes)
        for i, f in enumerate(given):
            if not isinstance(f, Fix):
                raise OdokitInputError(
                    f"Expected `fixes` to hold Fix objects, got {type(f).__name__} at position {i}"
                )
        self._t = as_time(t_ref, "t_ref")
        ordered = sorted(given, key=lambda f: f.t)  # stable: equal times in order
        inside = [f for f in ordered if f.t >= self._t or same_time(f.t, self._t)]
        self._before = len(ordered) - len(inside)
        self._fixes = inside
        self._next = 0  # the next fix to apply
        self._limits = gate_limits(gate)
        x = as_pose(pose0).tolist()
        self._x: Pose = (x[0], x[1], x[2])
        self._p, known = start_cov(cov0)
        self._open = not known  # the start rule, decided by the first chunk
        self._counts = FixCounts()
        self._row, self._done, self._last = 0, 0.0, -1  # cursor; last row recorded

    @property
    def counts(self) -> FixCounts:
        """What became of the fixes (:class:`FixCounts`); ``outside`` counts those before
        ``t_ref`` and those after the last row run so far."""
        c = FixCounts()
        c.applied, c.rejected = self._counts.applied, self._counts.rejected
        c.no_effect = self._counts.no_effect
        c.outside = self._before + len(self._fixes) - self._next
        return c

    @property
    def applied(self) -> int:
        """How many fixes were applied (a gain that changed the state)."""
        return self._counts.applied

    def _due(self, t: float) -> bool:
        f = self._fixes[self._next] if self._next < len(self._fixes) else None
        return f is not None and (f.t <= t or same_time(f.t, t))

    def _fix(self) -> None:
        f = self._fixes[self._next]
        self._x, self._p, outcome = update_with_fix(self._x, self._p, f, self._limits)
        self._counts.count(outcome)
        self._next += 1

    def run(
        self, t: FloatArray, dl: FloatArray, dr: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        t = as_finite(t, "t", ndim=1)
        dl, dr = as_wheel_log(dl, dr)
        n = t.shape[0]
        if dl.shape != t.shape or n == 0:
            raise OdokitInputError(
                f"Expected `t`, `d_left` and `d_right` of one length >= 1, got {n} and "
                f"{dl.shape[0]}"
            )
        if not (t[0] > self._t and (n == 1 or np.diff(t).min() > 0)):
            raise OdokitInputError(
                f"Expected `t` to increase, from after the previous time {self._t}"
            )
        if self._open:  # the start rule: a fix at or before the first row finds it unknown
            if self._due(float(t[0])):
                self._p = UNKNOWN_SIX
            self._open = False
        while self._due(self._t):  # the fixes at the start
            self._fix()
        out = (np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)))
        self._row, self._done, self._last = 0, 0.0, -1
        while self._due(float(t[-1])):
            ft = self._fixes[self._next].t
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

""":class:`LogFilter`: the EKF of :mod:`odokit.core.ekf` over a log read in chunks,
vectorized between fixes (re-exported by :mod:`odokit.core.ekf`)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from odokit.core._fix_update import (
    UNKNOWN_SIX,
    Fix,
    FixCounts,
    as_robot,
    as_time,
    check_systematic,
    consider_fix,
    full_cov,
    gate_limits,
    quadratic,
    same_time,
    start_cov,
    update_with_fix,
)
from odokit.core._noise_args import RobotNoise, body_covariance, noise_model
from odokit.core._scalar import Pose, matrix, six_of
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
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import SystematicUncertainty, history
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

__all__ = ["LogFilter"]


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
    applied. ``systematic``: the consider filter (:class:`PoseEKF`).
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
        systematic: SystematicUncertainty | None = None,
    ) -> None:
        self._u = check_systematic(systematic)
        self._s = None if self._u is None else np.zeros((3, len(self._u.names)))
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
        if self._u is None or self._s is None:
            self._x, self._p, outcome = update_with_fix(self._x, self._p, f, self._limits)
        else:
            self._x, self._p, self._s, outcome = consider_fix(
                self._x, self._p, self._s, self._u.cov, f, self._limits
            )
        self._counts.count(outcome)
        self._next += 1

    def _cov(self) -> FloatArray:
        """The state's covariance: the random part plus ``S Sigma_p S^T``."""
        return full_cov(matrix(self._p), self._s, self._u)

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
                out[0][i], out[1][i] = self._x, self._cov()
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
            out[1][i] = out[3][i] = self._cov()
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
        p_end = covs[-1]
        if self._u is not None and self._s is not None:  # derivation 3: S continued
            sh = history(Trajectory.from_wheels(left, right, b, self._x), self._u, self._s)
            covs = covs + quadratic(sh, self._u.cov)
            self._s = sh[-1]
        done = r1 - r0  # rows r0 .. r1 - 1 completed: the first `done` samples
        out[0][r0:r1] = out[2][r0:r1] = poses[1 : done + 1]
        out[1][r0:r1] = out[3][r0:r1] = covs[1 : done + 1]
        self._last = max(self._last, r1 - 1)
        x = poses[-1].tolist()
        self._x, self._p = (x[0], x[1], x[2]), six_of(p_end)

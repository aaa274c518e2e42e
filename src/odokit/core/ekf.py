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

The start (``docs/filters.md``). ``cov0=UNKNOWN`` is the diffuse prior: x and y of
variance :data:`UNKNOWN_POSITION_VARIANCE` (1e30 m^2), the heading of variance
:data:`UNKNOWN_HEADING_VARIANCE` (pi^2), no correlations; the first fix then sets the
pose: at the start itself a pose fix gives exactly its ``z`` and ``R``, a position fix
its position and ``R`` with the heading kept at pi^2 until a heading fix, or motion
between position fixes, tells it; after motion from the unknown start (a first fix
later in the log) the Kalman update with these variances gives the position of the fix
to 1e-30 relative and weighs a heading fix against the pi^2 prior (its variance times
``1 - R_tt / pi^2``). ``cov0=None`` (not given) is a start known exactly (zero
covariance, dead reckoning) unless a fix falls at or before the end of the first sample:
then the start is taken as unknown, so that the fix initialises the filter instead of
meeting a zero covariance with zero gain.

The gate: with ``gate=p`` a fix whose normalized innovation squared ``y^T S^-1 y``
exceeds the ``p`` quantile of chi-square with the fix's dof (2 or 3) is rejected (the
state kept); ``odokit filter`` gates at :data:`DEFAULT_GATE`, the library not unless
asked. Each filter counts what became of its fixes (:class:`FixCounts`): applied (a gain
that changed the state), rejected (gated), of no effect (a gain that changes nothing: a
fix of variance 1e308, or a prior of zero covariance) and, for :class:`LogFilter`,
outside the log's time span.

:func:`run_with_fixes` runs a whole log with fixes at given samples, vectorized between
fixes, with either odokit's covariance or a constant diagonal process noise per second
(what ROS drivers publish), for the consistency study of :mod:`odokit.studies.consistency`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from odokit.core._noise_args import RobotNoise, body_covariance, noise_model
from odokit.core._scalar import (
    Pose,
    Six,
    correct_pose,
    matrix,
    six_of,
    valid_fix_floats,
)
from odokit.core.checks import (
    FloatArray,
    as_cov,
    as_finite,
    as_pose,
    as_wheel_log,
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
    "unknown_cov",
]


@dataclass(frozen=True)
class Fix:
    """An absolute measurement: ``z`` shape (3,) (pose) or (2,) (position), ``cov`` to match."""

    t: float
    z: FloatArray
    cov: FloatArray

    def __post_init__(self) -> None:
        t = self.t
        try:
            ok = (
                not isinstance(t, bool | np.bool_)
                and isinstance(t, int | float | np.integer | np.floating)
                and math.isfinite(float(t))
            )
        except OverflowError:  # an int beyond float64 (10**400)
            ok = False
        if not ok:
            raise OdokitInputError(
                f"Expected the fix time `t` to be a finite number, got {_short(t)}"
            )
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
            raise OdokitInputError("Expected the fix covariance `fix cov` to be symmetric")
        sym = 0.5 * c + 0.5 * c.T  # not 0.5 (c + c^T): that overflows near the limit
        # positive definite: the Cholesky factor of the matrix scaled to unit diagonal
        # (Jacobi), which neither overflows at 1e308 nor underflows at 1e-300
        d = np.sqrt(np.diag(sym)) if np.all(np.diag(sym) > 0) else None
        try:
            if d is None:
                raise np.linalg.LinAlgError
            np.linalg.cholesky(sym / d[:, None] / d[None, :])
        except np.linalg.LinAlgError:
            raise OdokitInputError(
                "Expected the fix covariance `fix cov` to be positive definite"
            ) from None
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "cov", sym)


def _short(v: object) -> str:
    """``repr(v)``, cut to 60 characters (10**400 has 401 digits)."""
    r = repr(v)
    return r if len(r) <= 60 else r[:40] + "..." + r[-10:]


# ---------------------------------------------------------------- the start and the gate
UNKNOWN = "unknown"
"""``cov0=UNKNOWN``: the start pose is unknown (the diffuse prior, module docstring)."""

UNKNOWN_POSITION_VARIANCE = 1e30
"""The variance of x and of y in the diffuse prior, m^2 (a standard deviation of 1e15 m)."""

UNKNOWN_HEADING_VARIANCE = math.pi**2
"""The variance of the heading in the diffuse prior, rad^2 (a heading uniform on the
circle has pi^2 / 3; wider than that says nothing more: headings wrap)."""

DEFAULT_GATE = 0.999
"""The gate of ``odokit filter``: a fix whose innovation's NIS exceeds this quantile of
chi-square with the fix's dof (2 or 3) is rejected."""

_UNKNOWN_SIX: Six = (
    UNKNOWN_POSITION_VARIANCE, 0.0, 0.0, UNKNOWN_POSITION_VARIANCE, 0.0, UNKNOWN_HEADING_VARIANCE
)  # fmt: skip


def unknown_cov() -> FloatArray:
    """The covariance of the diffuse prior: ``diag(1e30, 1e30, pi^2)``."""
    return matrix(_UNKNOWN_SIX)


def position_unknown(covs: ArrayLike) -> NDArray[np.bool_]:
    """Where (..., 3, 3) covariances still carry the diffuse prior's position (no fix with
    a position yet): x or y variance at least half :data:`UNKNOWN_POSITION_VARIANCE`."""
    c = np.asarray(covs, dtype=float)
    out: NDArray[np.bool_] = (c[..., 0, 0] >= 0.5 * UNKNOWN_POSITION_VARIANCE) | (
        c[..., 1, 1] >= 0.5 * UNKNOWN_POSITION_VARIANCE
    )
    return out


def _start(cov0: object) -> tuple[Six, bool]:
    """``cov0`` as six components and whether it was given (None: not given, zeros)."""
    if cov0 is None:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0), False
    if isinstance(cov0, str):
        if cov0 == UNKNOWN:
            return _UNKNOWN_SIX, True
        raise OdokitInputError(
            f"Expected `cov0` to be a 3 x 3 covariance, None or {UNKNOWN!r}, got {cov0!r}"
        )
    return six_of(as_cov(cov0)), True  # type: ignore[arg-type]


def gate_limits(gate: object) -> tuple[float, float] | None:
    """The NIS above which a position (2 dof) and a pose fix (3 dof) are rejected, for a
    gate probability in (0, 1); None for no gate."""
    if gate is None:
        return None
    if (
        isinstance(gate, bool | np.bool_)
        or not isinstance(gate, int | float | np.integer | np.floating)
        or not 0.0 < float(gate) < 1.0
    ):
        raise OdokitInputError(
            f"Expected `gate` to be a probability in (0, 1) (the chi-square quantile of the "
            f"innovation's NIS, e.g. 0.999) or None for no gate, got {_short(gate)}"
        )
    from odokit.core.stats import chi2_quantile  # scipy.special, only with a gate

    return chi2_quantile(float(gate), 2), chi2_quantile(float(gate), 3)


def innovation_nis(x: Pose, p: Six, fix: Fix) -> float:
    """The fix's normalized innovation squared ``y^T S^-1 y``, ``S = H P H^T + R`` (heading
    innovation wrapped); ``S`` scaled to unit diagonal first, so that the diffuse prior
    and fixes at the float64 extremes neither overflow nor lose it (inf if it overflows)."""
    m = fix.z.size
    z = fix.z.tolist()
    with overflow_guard():
        yl = [z[0] - x[0], z[1] - x[1]]
        if m == 3:
            yl.append(math.remainder(z[2] - x[2], 2 * math.pi))
        y = np.array(yl)
        s = matrix(p)[:m, :m] + fix.cov
        d = np.sqrt(np.diag(s))
        yn = y / d
        v = float(yn @ np.linalg.solve(s / d[:, None] / d[None, :], yn))
    return v if v >= 0.0 else (math.inf if math.isnan(v) else 0.0)


APPLIED, REJECTED, NO_EFFECT = "applied", "rejected", "no effect"


def _update(x: Pose, p: Six, fix: Fix, limits: tuple[float, float] | None) -> tuple[Pose, Six, str]:
    """One fix: rejected by the gate (the state kept), applied, or of no effect (a gain
    that changes nothing, e.g. a variance of 1e308 or a prior of zero covariance)."""
    if p == _UNKNOWN_SIX:  # the unknown start itself: the fix sets the pose (the limit)
        z, c = fix.z.tolist(), fix.cov.tolist()
        if len(z) == 3:
            return (z[0], z[1], z[2]), six_of(fix.cov), APPLIED
        return (z[0], z[1], x[2]), (c[0][0], c[0][1], 0.0, c[1][1], 0.0, p[5]), APPLIED
    if limits is not None and not innovation_nis(x, p, fix) <= limits[fix.z.size - 2]:
        return x, p, REJECTED
    x1, p1 = correct_pose(x, p, fix.z, fix.cov)
    if _below_rounding(x, p, x1, p1):
        return x, p, NO_EFFECT
    return x1, p1, APPLIED


_EPS4 = 4.0 * 2.220446049250313e-16


def _below_rounding(x: Pose, p: Six, x1: Pose, p1: Six) -> bool:
    """Whether a correction changed the state by no more than rounding: each coordinate by
    at most 4 eps of its size and standard deviation, each covariance entry by at most
    4 eps of ``sqrt(P_ii P_jj)`` (a fix of variance 1e308 gives gains of 1e-312, whose
    products leave changes of that order in entries that were zero)."""
    sd = [math.sqrt(p[0]), math.sqrt(p[3]), math.sqrt(p[5])]
    for i in range(3):
        if abs(x1[i] - x[i]) > _EPS4 * (abs(x[i]) + sd[i]):
            return False
    for k, (i, j) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
        if abs(p1[k] - p[k]) > _EPS4 * sd[i] * sd[j]:
            return False
    return True


class FixCounts:
    """What became of the fixes: ``applied`` (a gain that changed the state),
    ``rejected`` (beyond the gate), ``no_effect`` (applied, but the state is unchanged:
    no information), ``outside`` (outside the log's time span, :class:`LogFilter`)."""

    def __init__(self) -> None:
        self.applied = self.rejected = self.no_effect = self.outside = 0

    def count(self, outcome: str) -> None:
        if outcome == APPLIED:
            self.applied += 1
        elif outcome == REJECTED:
            self.rejected += 1
        else:
            self.no_effect += 1

    def as_dict(self) -> dict[str, int]:
        return {
            "fixes_applied": self.applied,
            "fixes_rejected": self.rejected,
            "fixes_no_effect": self.no_effect,
            "fixes_outside": self.outside,
        }


def _robot(robot: object) -> DiffDrive:
    if not isinstance(robot, DiffDrive):
        raise OdokitInputError(f"Expected `robot` to be a DiffDrive, got {type(robot).__name__}")
    return robot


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
        six, given = _start(cov0)
        self.odo = _Odometry(_robot(robot), noise, counter_bits=counter_bits, pose0=pose0)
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
            p0, self._open = _UNKNOWN_SIX, None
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
                self.odo.set_state(self.odo.state()[0], _UNKNOWN_SIX)
            elif self._open == "first":  # redo the first sample from the unknown start
                self._split(*self._first[:1], _UNKNOWN_SIX, self._first[1], [])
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
        x, p, outcome = _update(*self.odo.state(), fix, self._limits)
        if outcome == APPLIED:
            self.odo.set_state(x, p)
        self.counts.count(outcome)


def same_time(a: float, b: float) -> bool:
    """Whether two times are equal to ``1e-12`` relative (a fix at a reading's time)."""
    return abs(a - b) <= 1e-12 * max(abs(a), abs(b))


@dataclass(frozen=True)
class FilterRun:
    """The filter's poses and covariances over a log (unpacks as ``poses, covs``).

    ``poses`` shape (N + 1, 3) and ``covs`` shape (N + 1, 3, 3): the prediction before the
    first sample and after each sample, before any fixes applied there; ``counts`` what
    became of the fixes (:class:`FixCounts`).
    """

    poses: FloatArray
    covs: FloatArray
    counts: FixCounts

    def __iter__(self) -> Iterator[FloatArray]:
        return iter((self.poses, self.covs))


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
    if constant_q is None:
        r = dead_reckon(dl, dr, robot, pose0=x, cov0=p, noise=noise, engine="numpy")
        return r.poses, r.covs
    poses = integrate(dl, dr, robot.wheel_base, x)
    qp, qt = constant_q
    z = np.zeros_like(dt)
    u = np.array((qp * dt, z, z, qp * dt, z, qt * dt))
    with overflow_guard():
        covs = accumulate_covariance(poses, u, p)
    finite_result(covs[-1], "covariance", named("constant_q", "dt", "cov0"))
    return poses, covs


def _indexed_fixes(fixes: object, n: int) -> dict[int, list[Fix]]:
    """``fixes`` checked: ``(k, Fix)`` pairs with whole ``0 <= k <= n``, grouped by ``k``."""
    what = "Expected `fixes` to be a sequence of (k, Fix) pairs (a Fix applied after sample k)"
    if isinstance(fixes, Fix | str | bytes | dict):
        raise OdokitInputError(f"{what}, got {type(fixes).__name__}")
    try:
        items = list(fixes)  # type: ignore[call-overload]
    except TypeError:
        raise OdokitInputError(f"{what}, got {type(fixes).__name__}") from None
    pairs = []
    for i, item in enumerate(items):
        if not isinstance(item, tuple | list) or len(item) != 2:
            raise OdokitInputError(f"{what}, got {_short(item)} at position {i}")
        k, fix = item
        if isinstance(k, bool | np.bool_) or not isinstance(k, int | np.integer):
            raise OdokitInputError(
                f"Expected every fix's sample index `k` to be a whole number, got {_short(k)} "
                f"at position {i}"
            )
        if not isinstance(fix, Fix):
            raise OdokitInputError(
                f"Expected `fixes` to pair each index with a Fix, got {type(fix).__name__} at "
                f"position {i}"
            )
        if not 0 <= k <= n:
            raise OdokitInputError(f"Expected every fix's sample index in [0, {n}], got {k}")
        pairs.append((int(k), fix))
    at: dict[int, list[Fix]] = {}
    for k, fix in sorted(pairs, key=lambda kf: kf[0]):  # stable: same-sample order kept
        at.setdefault(k, []).append(fix)
    return at


def run_with_fixes(
    dl: ArrayLike,
    dr: ArrayLike,
    dt: ArrayLike,
    robot: DiffDrive,
    fixes: Sequence[tuple[int, Fix]],
    *,
    noise: RobotNoise = None,
    constant_q: tuple[float, float] | None = None,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | str | None = None,
    gate: float | None = None,
) -> FilterRun:
    """The EKF over a log, fixes applied after the samples given.

    ``fixes`` holds ``(k, fix)`` pairs: ``fix`` is applied after sample ``k`` (0 <= k <= N;
    0 is before the first sample). Several fixes at one sample are applied one after the
    other, in the order given. Process noise: odokit's wheel model (``noise``: WheelNoise,
    SlipNoise or their sum, as :func:`odokit.dead_reckon`) or a constant diagonal
    ``(q_position, q_heading)`` per second (``constant_q``, each >= 0); ``dt`` the samples'
    durations (> 0). ``cov0``: as :class:`PoseEKF` (None: zero, unless a fix is at or
    before the end of the first sample, ``k <= 1``, which then sets the pose from the
    unknown start; :data:`UNKNOWN`: the diffuse prior). ``gate``: as :class:`PoseEKF`.
    """
    robot = _robot(robot)
    d_left, d_right = as_wheel_log(dl, dr)
    n = d_left.shape[0]
    steps = as_finite(dt, "dt", ndim=1)
    if steps.shape != (n,):
        raise OdokitInputError(
            f"Expected `dt` to have one duration per sample ({n}), got {steps.shape[0]}"
        )
    if n and not steps.min() > 0.0:
        raise OdokitInputError(f"Expected every `dt` to be > 0, got {steps.min()}")
    if (noise is None) == (constant_q is None):
        raise OdokitInputError("give exactly one of `noise` and `constant_q`")
    q: tuple[float, float] | None = None
    if constant_q is not None:
        qa = as_finite(constant_q, "constant_q", ndim=1)
        if qa.shape != (2,) or not qa.min() >= 0.0:
            raise OdokitInputError(
                "Expected `constant_q` to be (q_position, q_heading), two numbers >= 0 (m^2/s, "
                f"rad^2/s), got {qa.tolist()}"
            )
        q = (float(qa[0]), float(qa[1]))
    limits = gate_limits(gate)
    at = _indexed_fixes(fixes, n)
    six, given = _start(cov0)
    if not given and any(k <= 1 for k in at):
        six = _UNKNOWN_SIX  # the start rule
    counts = FixCounts()
    poses = np.empty((n + 1, 3))
    covs = np.empty((n + 1, 3, 3))
    x, p = as_pose(pose0).copy(), matrix(six)
    poses[0], covs[0] = x, p
    start = 0
    for stop in sorted(set(at) | {n}):
        if stop > start:
            sp, sc = _segment(
                d_left[start:stop],
                d_right[start:stop],
                steps[start:stop],
                robot,
                x,
                p,
                noise,
                q,
            )
            poses[start + 1 : stop + 1] = sp[1:]
            covs[start + 1 : stop + 1] = sc[1:]
            x, p = sp[-1].copy(), np.array(sc[-1])
        if stop in at:
            xt: Pose = (float(x[0]), float(x[1]), float(x[2]))
            pt = six_of(p)
            for fix in at[stop]:
                xt, pt, outcome = _update(xt, pt, fix, limits)
                counts.count(outcome)
            x, p = np.array(xt), matrix(pt)
        start = stop
    return FilterRun(poses, covs, counts)


def _time(t: object, name: str) -> float:
    """A finite real number (not bool), as a float."""
    try:
        ok = (
            not isinstance(t, bool | np.bool_)
            and isinstance(t, int | float | np.integer | np.floating)
            and math.isfinite(float(t))
        )
    except OverflowError:
        ok = False
    if not ok:
        raise OdokitInputError(f"Expected `{name}` to be a finite number, got {_short(t)}")
    return float(t)  # type: ignore[arg-type]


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
        b, kl, kr, slip = noise_model(_robot(robot), 0.0, 0.0, noise)  # WheelNoise + SlipNoise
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
        self._t = _time(t_ref, "t_ref")
        ordered = sorted(given, key=lambda f: f.t)  # stable: equal times in order
        inside = [f for f in ordered if f.t >= self._t or same_time(f.t, self._t)]
        self._before = len(ordered) - len(inside)
        self._fixes = inside
        self._next = 0  # the next fix to apply
        self._limits = gate_limits(gate)
        x = as_pose(pose0).tolist()
        self._x: Pose = (x[0], x[1], x[2])
        self._p, known = _start(cov0)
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
        self._x, self._p, outcome = _update(self._x, self._p, f, self._limits)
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
                self._p = _UNKNOWN_SIX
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

""":func:`run_with_fixes`: the EKF of :mod:`odokit.core.ekf` over a whole log, fixes at given
samples, vectorized between them (re-exported by :mod:`odokit.core.ekf`)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from odokit.core._fix_update import (
    UNKNOWN_SIX,
    Fix,
    FixCounts,
    as_robot,
    consider_fix,
    gate_limits,
    short_repr,
    start_cov,
    update_with_fix,
)
from odokit.core._noise_args import RobotNoise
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
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.engine import accumulate_covariance
from odokit.core.kinematics import integrate_unchecked
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import SystematicUncertainty
from odokit.errors import OdokitInputError

__all__ = ["FilterRun", "run_with_fixes"]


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
    systematic: tuple[SystematicUncertainty, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
    """Prediction over samples between fixes: the wheel model or a constant diagonal;
    the poses, the covariances, the final random covariance and, with ``systematic``
    (its uncertainty and the sensitivity at the start), the final sensitivity."""
    if constant_q is None:
        unc, s0 = (None, None) if systematic is None else systematic
        r = dead_reckon(
            dl, dr, robot, pose0=x, cov0=p, noise=noise, engine="numpy", systematic=unc,
            sensitivity0=s0,
        )  # fmt: skip
        s1 = None if r.sensitivity is None else r.sensitivity[-1]
        return r.poses, r.covs, r.random_cov, s1
    with overflow_guard():  # inputs checked by the caller; the poses' finiteness here
        poses = integrate_unchecked(dl, dr, robot.wheel_base, x)
    finite_result(poses[-1], "pose", named("d_left", "d_right", "pose0"))
    qp, qt = constant_q
    z = np.zeros_like(dt)
    u = np.array((qp * dt, z, z, qp * dt, z, qt * dt))
    with overflow_guard():
        covs = accumulate_covariance(poses, u, p)
    finite_result(covs[-1], "covariance", named("constant_q", "dt", "cov0"))
    return poses, covs, covs[-1], None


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
            raise OdokitInputError(f"{what}, got {short_repr(item)} at position {i}")
        k, fix = item
        if isinstance(k, bool | np.bool_) or not isinstance(k, int | np.integer):
            raise OdokitInputError(
                f"Expected every fix's sample index `k` to be a whole number, got {short_repr(k)} "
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


def _check_q(constant_q: ArrayLike | None, systematic: object) -> tuple[float, float] | None:
    """``constant_q`` as two floats >= 0 (or None); ``systematic`` only without it."""
    q: tuple[float, float] | None = None
    if constant_q is not None:
        qa = as_finite(constant_q, "constant_q", ndim=1)
        if qa.shape != (2,) or not qa.min() >= 0.0:
            raise OdokitInputError(
                "Expected `constant_q` to be (q_position, q_heading), two numbers >= 0 (m^2/s, "
                f"rad^2/s), got {qa.tolist()}"
            )
        q = (float(qa[0]), float(qa[1]))
    if systematic is not None and (
        constant_q is not None or not isinstance(systematic, SystematicUncertainty)
    ):
        raise OdokitInputError(
            "Expected `systematic` to be a SystematicUncertainty, with `noise` (the wheel "
            f"model), got {type(systematic).__name__}"
            + (" with `constant_q`" if constant_q is not None else "")
        )
    return q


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
    systematic: SystematicUncertainty | None = None,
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
    ``systematic``: the consider filter (:class:`PoseEKF`), with ``noise`` only.
    """
    robot = as_robot(robot)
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
    q = _check_q(constant_q, systematic)
    limits = gate_limits(gate)
    at = _indexed_fixes(fixes, n)
    six, given = start_cov(cov0)
    if not given and any(k <= 1 for k in at):
        six = UNKNOWN_SIX  # the start rule
    counts = FixCounts()
    poses = np.empty((n + 1, 3))
    covs = np.empty((n + 1, 3, 3))
    x, p = as_pose(pose0).copy(), matrix(six)
    poses[0], covs[0] = x, p
    sens = None if systematic is None else np.zeros((3, len(systematic.names)))
    start = 0
    for stop in sorted(set(at) | {n}):
        if stop > start:
            sp, sc, p, sens = _segment(
                d_left[start:stop], d_right[start:stop], steps[start:stop], robot, x, p,
                noise, q, None if systematic is None or sens is None else (systematic, sens),
            )  # fmt: skip
            poses[start + 1 : stop + 1] = sp[1:]
            covs[start + 1 : stop + 1] = sc[1:]
            x, p = sp[-1].copy(), np.array(p)
        if stop in at:
            xt: Pose = (float(x[0]), float(x[1]), float(x[2]))
            pt = six_of(p)
            for fix in at[stop]:
                if systematic is None or sens is None:
                    xt, pt, outcome = update_with_fix(xt, pt, fix, limits)
                else:
                    xt, pt, sens, outcome = consider_fix(xt, pt, sens, systematic.cov, fix, limits)
                counts.count(outcome)
            x, p = np.array(xt), matrix(pt)
        start = stop
    return FilterRun(poses, covs, counts)

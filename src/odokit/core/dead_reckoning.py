"""Dead reckoning of a whole encoder log with the covariance history.

Each sample's wheel increments ``(d_left[i], d_right[i])`` are an exact arc
(:mod:`odokit.core.kinematics`); its world-frame motion covariance ``U_i`` is Chong &
Kleeman eq. 25 (:mod:`odokit.core.chong_kleeman`), and the covariance history is
accumulated by :mod:`odokit.core.engine` (Kelly eq. 9 in discrete form, blocked sums or
the compiled recursion). A :class:`~odokit.core.error_model.SlipNoise` adds its distance
and heading input variances to the wheel noise's over each arc (Kelly eq. 11 with the sum
of the two densities, :func:`odokit.core._noise_args.body_covariance`). A
:class:`~odokit.core.systematic_uncertainty.SystematicUncertainty` adds the calibrated
parameters' own uncertainty, ``S_k Sigma_p S_k^T`` (fully correlated along the path; its
derivations 1-3), to every covariance, whichever engine computed the random part.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from odokit.core import _sym
from odokit.core._noise_args import RobotNoise, body_covariance, noise_model
from odokit.core.checks import (
    FloatArray,
    as_cov,
    as_pose,
    as_wheel_log,
    finite_result,
    named,
    overflow_guard,
)
from odokit.core.chong_kleeman import COV_GROWTH, WHEEL_NAMES, wheel_densities
from odokit.core.engine import history_in_chunks, use_kernel
from odokit.core.error_model import SlipNoise
from odokit.core.kinematics import check_headings, integrate_unchecked
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import SystematicUncertainty, history
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

__all__ = ["DeadReckoning", "dead_reckon"]


@dataclass(frozen=True)
class DeadReckoning:
    """Poses and first-order covariances of a dead-reckoned log.

    Attributes
    ----------
    poses : ndarray, shape (N + 1, 3)
        ``[x, y, theta]`` before the first sample and after each sample; ``theta``
        accumulated (not wrapped), rad.
    covs : ndarray, shape (N + 1, 3, 3)
        World-frame covariance of each pose (with a systematic uncertainty: its part
        ``S_k Sigma_p S_k^T`` included).
    sensitivity : ndarray, shape (N + 1, 3, n) or None
        With a systematic uncertainty: ``S_k``, the pose error per unit error of each of
        its parameters (to continue a chunk: ``sensitivity0=r.sensitivity[-1]`` and
        ``cov0=r.random_cov``); None without.
    systematic : SystematicUncertainty or None
        The systematic uncertainty the covariances include.
    """

    poses: FloatArray
    covs: FloatArray
    sensitivity: FloatArray | None = None
    systematic: SystematicUncertainty | None = None

    @property
    def pose(self) -> FloatArray:
        """The final pose, shape (3,)."""
        out: FloatArray = self.poses[-1]
        return out

    @property
    def cov(self) -> FloatArray:
        """The final covariance, shape (3, 3)."""
        out: FloatArray = self.covs[-1]
        return out

    @property
    def random_cov(self) -> FloatArray:
        """The final covariance without the systematic part, ``P_N - S_N Sigma_p S_N^T``
        (shape (3, 3)): the ``cov0`` that continues the log with ``sensitivity0``."""
        if self.sensitivity is None or self.systematic is None:
            return self.cov
        s = self.sensitivity[-1]
        out: FloatArray = self.cov - s @ self.systematic.cov @ s.T
        return 0.5 * (out + out.T)


def dead_reckon(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float | DiffDrive,
    k_left: float = 0.0,
    k_right: float = 0.0,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    *,
    noise: RobotNoise = None,
    engine: str = "auto",
    systematic: SystematicUncertainty | None = None,
    sensitivity0: ArrayLike | None = None,
) -> DeadReckoning:
    """Dead-reckon a log of wheel increments, with the covariance after every sample.

    Parameters
    ----------
    d_left, d_right : array_like, shape (N,)
        Distance travelled by each wheel during each sample, m (negative backward).
    wheel_base : float or DiffDrive
        Distance between the wheels, m (> 0), or the robot.
    k_left, k_right : float
        Wheel-noise constants, m^(1/2) (Chong & Kleeman eq. 4; >= 0).
    noise : WheelNoise, SlipNoise or their sum, optional
        The robot's error model instead of ``k_left, k_right`` (a SlipNoise alone may
        also be given with them): the SlipNoise's input variances over each arc are added
        to the wheel noise's (:class:`~odokit.core.error_model.SlipNoise`).
    pose0 : array_like, shape (3,)
        Initial pose ``[x, y, theta]``.
    cov0 : array_like, shape (3, 3), optional
        Initial covariance (symmetric positive semi-definite); zero if omitted.
    engine : {"auto", "numpy", "numba"}
        ``"numpy"``: the vectorized blocked sums (module docstring). ``"numba"``: a
        compiled sample-by-sample recursion (optional extra ``odokit[fast]``), about four
        times faster on long logs. ``"auto"`` takes numba for long logs when it is
        installed. Both give the same result to rounding (1e-13 relative, tested). With
        a nonzero SlipNoise, numba's recursion runs on the arcs' combined input densities
        (the kernel of :func:`odokit.core.kelly.propagate`) after the poses are
        integrated by numpy.
    systematic : SystematicUncertainty, optional
        The uncertainty of the calibrated systematic parameters (calibration fit plus
        between-set variation): ``S_k Sigma_p S_k^T`` is added to every covariance, after
        either engine computed the random part (numpy's sensitivities,
        :mod:`odokit.core.systematic_uncertainty`); ``cov0`` is then the random part of
        the initial covariance.
    sensitivity0 : array_like, shape (3, n), optional
        With ``systematic``: the sensitivity at ``pose0`` (a chunk continued; zero if
        omitted).

    Returns
    -------
    DeadReckoning
        ``.poses`` shape (N + 1, 3) and ``.covs`` shape (N + 1, 3, 3).

    References
    ----------
    Chong & Kleeman 1997, eqs. 21, 23, 25; Kelly 2002, eqs. 9, 11.

    Examples
    --------
    The path of Chong & Kleeman's Table 1, column (II), in one arc:

    >>> r = dead_reckon([3.0], [1.0], 0.4, k_left=0.003, k_right=0.002)
    >>> r.poses.shape, r.covs.shape
    ((2, 3), (2, 3, 3))
    >>> np.round(np.sqrt(np.diag(r.cov)), 6).tolist()  # Table 1 (II): 3.473e-3, 6.494e-3, 0.01392
    [0.003473, 0.006494, 0.013919]

    A turn on the spot by 1 rad with heading slip: eq. 28's ``(k_L^2 + k_R^2) (B / 2) / B^2``
    plus ``turn_heading^2 * 1 rad``:

    >>> from odokit.core.error_model import SlipNoise, WheelNoise
    >>> noise = WheelNoise(0.003, 0.002) + SlipNoise(turn_heading=0.03)
    >>> round(float(dead_reckon([-0.2], [0.2], 0.4, noise=noise).cov[2, 2]), 10)
    0.00091625
    """
    dl, dr = as_wheel_log(d_left, d_right)
    b, kl, kr, slip = noise_model(wheel_base, k_left, k_right, noise)
    p0 = as_pose(pose0, "pose0")
    c0 = as_cov(cov0, "cov0")
    if systematic is not None and not isinstance(systematic, SystematicUncertainty):
        raise OdokitInputError(
            "Expected `systematic` to be a SystematicUncertainty or None, got "
            f"{type(systematic).__name__}"
        )
    if sensitivity0 is not None and systematic is None:
        raise OdokitInputError("`sensitivity0` needs `systematic` (the parameters it is for)")
    with overflow_guard():
        check_headings((dr - dl) / b, p0[2:], named("d_left", "d_right", "wheel_base"))
        r = _reckon(dl, dr, b, (kl, kr, slip), p0, c0, engine)
    if systematic is not None:
        r = _with_systematic(r, dl, dr, b, systematic, sensitivity0)
    check_headings(np.zeros(0), r.poses[-1:, 2], named("pose0", "d_left", "d_right", "wheel_base"))
    # overflow propagates to the end (running sums of poses and of covariances), so the
    # last sample tells whether any sample overflowed: O(1), not a pass over the history
    finite_result(r.poses[-1], "pose", "`pose0`, `d_left`, `d_right` and `wheel_base`")
    finite_result(r.covs[-1], "covariance", named(*WHEEL_NAMES, "cov0"), COV_GROWTH)
    return r


def _with_systematic(
    r: DeadReckoning,
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    systematic: SystematicUncertainty,
    sensitivity0: ArrayLike | None,
) -> DeadReckoning:
    """``r`` with ``S_k Sigma_p S_k^T`` added (derivations 1-3 of
    :mod:`odokit.core.systematic_uncertainty`), on ``r``'s own poses."""
    traj = Trajectory(r.poses, 0.5 * (dl + dr), (dr - dl) / b, None, dl, dr, b)
    with overflow_guard():
        s = history(traj, systematic, sensitivity0)
        extra = np.einsum("kia,ab,kjb->kij", s, systematic.cov, s, optimize=True)
        covs = r.covs + 0.5 * (extra + np.swapaxes(extra, 1, 2))
    return DeadReckoning(r.poses, covs, s, systematic)


def _reckon(
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    noise: tuple[float, float, SlipNoise],
    p0: FloatArray,
    c0: FloatArray,
    engine: str,
) -> DeadReckoning:
    kl, kr, slip = noise
    n = dl.shape[0]
    if use_kernel(engine, n) and (kl or kr or slip or np.any(c0)):
        from odokit.core._kernels import covariance_history, dead_reckon_compiled

        p6 = np.array(_sym.from_matrix(c0))
        if not slip:
            return DeadReckoning(*dead_reckon_compiled(dl, dr, b, kl, kr, p0, p6))
        poses = integrate_unchecked(dl, dr, b, p0)
        ds, dth = 0.5 * (dl + dr), (dr - dl) / b
        q_ss, q_st, q_tt = wheel_densities(dl, dr, kl, kr, b)  # Chong & Kleeman eq. 4
        s_ss, s_tt = slip.input_variances(ds, dth)
        q = (q_ss + s_ss, q_st, q_tt + s_tt)
        return DeadReckoning(poses, covariance_history(ds, dth, q, poses, p6))
    if kl == 0.0 and kr == 0.0 and not slip and not np.any(c0):
        return DeadReckoning(integrate_unchecked(dl, dr, b, p0), np.zeros((n + 1, 3, 3)))
    # in cache-sized chunks carrying pose and covariance (odokit.core.engine)
    body = body_covariance(kl, kr, b, slip)
    return DeadReckoning(*history_in_chunks(dl, dr, b, p0, c0, body))

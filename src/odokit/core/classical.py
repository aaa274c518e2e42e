"""The classical odometry error model (Chong & Kleeman eqs. 1-3).

A move is a rotation ``alpha`` followed by a translation ``D``::

    [x, y, theta] <- [x + D cos(theta + alpha), y + D sin(theta + alpha), theta + alpha]

(eq. 1), with uncorrelated errors of variances ``var_distance`` and ``var_rotation`` on
``D`` and ``alpha``, propagated to first order (eqs. 2-3). The model is inconsistent:
one move of ``2D`` and two moves of ``D`` give different covariances even when the second
pair's input variances add up to the first's (Chong & Kleeman, section 1). It is kept as
the baseline that the wheel-noise model replaces.

World-frame covariances; ``theta`` accumulated, rad.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from odokit.core._noise_args import RobotNoise, wheel_only
from odokit.core.checks import (
    FloatArray,
    as_cov,
    as_finite,
    as_finite_scalar,
    as_nonnegative_scalar,
    as_pose,
    as_wheel_log,
    finite_result,
    named,
    overflow_guard,
)
from odokit.core.chong_kleeman import COV_GROWTH, WHEEL_NAMES
from odokit.core.dead_reckoning import DeadReckoning
from odokit.core.engine import accumulate_covariance
from odokit.core.robot import DiffDrive

__all__ = ["classical_jacobians", "classical_predict", "classical_step"]


def classical_jacobians(
    pose: ArrayLike, distance: float, rotation: float
) -> tuple[FloatArray, FloatArray]:
    """Jacobians of eq. 1: ``J_out_pose`` (3, 3) and ``J_out_input`` (3, 2) for (D, alpha).

    References
    ----------
    Chong & Kleeman 1997, eq. 3.
    """
    p = as_pose(pose, "pose")
    d = float(as_finite(distance, "distance"))
    phi = p[2] + float(as_finite(rotation, "rotation"))
    c, s = np.cos(phi), np.sin(phi)
    j_pose = np.array([[1.0, 0.0, -d * s], [0.0, 1.0, d * c], [0.0, 0.0, 1.0]])
    j_input = np.array([[c, -d * s], [s, d * c], [0.0, 1.0]])
    return j_pose, j_input


def classical_step(
    pose: ArrayLike,
    cov: ArrayLike | None,
    distance: float,
    rotation: float,
    var_distance: float,
    var_rotation: float,
) -> tuple[FloatArray, FloatArray]:
    """One move of the classical model: eq. 1 for the mean, eq. 2 for the covariance.

    Examples
    --------
    The paper's inconsistency example with D = 1, var_distance = 0.01, var_rotation = 0.001:

    >>> p, c = classical_step([0, 0, 0], None, 2.0, 0.0, 0.01, 0.001)
    >>> c.round(6).tolist()
    [[0.01, 0.0, 0.0], [0.0, 0.004, 0.002], [0.0, 0.002, 0.001]]
    """
    p = as_pose(pose, "pose")
    p_cov = as_cov(cov, "cov")
    vd = as_nonnegative_scalar(var_distance, "var_distance")
    va = as_nonnegative_scalar(var_rotation, "var_rotation")
    d = as_finite_scalar(distance, "distance")
    a = as_finite_scalar(rotation, "rotation")
    with overflow_guard():
        new, out = _step(p, p_cov, d, a, vd, va)
    return _checked(new, out)


def classical_predict(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float | DiffDrive,
    k_left: float = 0.0,
    k_right: float = 0.0,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    *,
    noise: RobotNoise = None,
) -> DeadReckoning:
    """The classical model driven by the same wheel moves and wheel noise as eq. 4.

    Each move ``(L, R)`` becomes ``D = (L + R) / 2`` and ``alpha = (R - L) / B`` with the
    variances the wheel noise gives them, their correlation dropped as the classical model
    assumes: ``var_D = (k_L^2 |L| + k_R^2 |R|) / 4``, ``var_alpha = (k_L^2 |L| + k_R^2 |R|)
    / B^2``. Moves are taken as given (a rotation then a translation), so the mean differs
    from the exact arc unless the moves are short. ``noise`` is a WheelNoise (or a sum
    whose SlipNoise is zero): a nonzero SlipNoise is refused (``OdokitInputError``).

    Returns
    -------
    DeadReckoning
        ``.poses`` (N + 1, 3), ``.covs`` (N + 1, 3, 3).
    """
    dl, dr = as_wheel_log(d_left, d_right)
    b, kl, kr = wheel_only(wheel_base, k_left, k_right, noise, "classical_predict")
    pose = as_pose(pose0, "pose0")
    cov = as_cov(cov0, "cov0")
    with overflow_guard():
        poses, covs = _predict(dl, dr, b, kl, kr, pose, cov)
    # overflow runs on to the last sample (running sums of poses and covariances)
    _checked(poses[-1], covs[-1])
    return DeadReckoning(poses, covs)


def _predict(
    dl: FloatArray, dr: FloatArray, b: float, kl: float, kr: float, p0: FloatArray, c0: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Eqs. 1-3 for a whole log at once, on checked inputs (vectorized, no Python loop).

    The running sums of eq. 1 add in the order of a move-by-move loop (the same poses to
    the last bit). In eq. 2, ``J_pose`` (eq. 3) is the transition ``T(d)`` of the move's
    displacement ``d = D (cos phi, sin phi)``, so the covariance history is the engine's
    (:func:`odokit.core.engine.accumulate_covariance`) with the input term
    ``U = J_input diag(var_D, var_alpha) J_input^T`` of each move.
    """
    q = kl * kl * np.abs(dl) + kr * kr * np.abs(dr)
    d, vd, va = 0.5 * (dl + dr), 0.25 * q, q / (b * b)
    n = dl.shape[0]
    run = np.empty((3, n + 1))
    run[:, 0] = p0
    run[2, 1:] = (dr - dl) / b
    np.cumsum(run[2], out=run[2])  # phi = theta + alpha
    c, s = np.cos(run[2, 1:]), np.sin(run[2, 1:])
    np.multiply(d, c, out=run[0, 1:])  # eq. 1
    np.multiply(d, s, out=run[1, 1:])
    np.cumsum(run[0], out=run[0])
    np.cumsum(run[1], out=run[1])
    poses = np.ascontiguousarray(run.T)
    vad = va * d
    # U (six components): J_input = [[c, -D s], [s, D c], [0, 1]] (eq. 3)
    u = np.array(
        (
            vd * c * c + vad * d * s * s,
            (vd - vad * d) * c * s,
            -vad * s,
            vd * s * s + vad * d * c * c,
            vad * c,
            va,
        )
    )
    return poses, accumulate_covariance(poses, u, c0)


def _checked(pose: FloatArray, cov: FloatArray) -> tuple[FloatArray, FloatArray]:
    if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(cov))):
        finite_result(pose, "pose", named("pose0", "d_left", "d_right", "wheel_base"))
        finite_result(cov, "covariance", named(*WHEEL_NAMES, "cov0"), COV_GROWTH)
    return pose, cov


def _step(
    p: FloatArray, p_cov: FloatArray, d: float, a: float, vd: float, va: float
) -> tuple[FloatArray, FloatArray]:
    """Eqs. 1-3 on checked inputs (a non-finite result is the caller's to refuse)."""
    phi = p[2] + a
    c, s = np.cos(phi), np.sin(phi)
    j_pose = np.array([[1.0, 0.0, -d * s], [0.0, 1.0, d * c], [0.0, 0.0, 1.0]])  # eq. 3
    j_input = np.array([[c, -d * s], [s, d * c], [0.0, 1.0]])
    new = np.array([p[0] + d * c, p[1] + d * s, phi])  # eq. 1
    out = j_pose @ p_cov @ j_pose.T + j_input @ np.diag([vd, va]) @ j_input.T  # eq. 2
    return new, 0.5 * (out + out.T)

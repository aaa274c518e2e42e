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

from odokit._validation import (
    FloatArray,
    as_cov,
    as_finite,
    as_nonnegative_scalar,
    as_pose,
    as_wheel_log,
)
from odokit.core.dead_reckoning import DeadReckoning
from odokit.core.error_model import WheelNoise, wheel_model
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
    d = float(as_finite(distance, "distance"))
    a = float(as_finite(rotation, "rotation"))
    j_pose, j_input = classical_jacobians(p, d, a)
    phi = p[2] + a
    new = np.array([p[0] + d * np.cos(phi), p[1] + d * np.sin(phi), phi])  # eq. 1
    out = j_pose @ p_cov @ j_pose.T + j_input @ np.diag([vd, va]) @ j_input.T  # eq. 2
    return new, 0.5 * (out + out.T)


def classical_predict(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float | DiffDrive,
    k_left: float = 0.0,
    k_right: float = 0.0,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    *,
    noise: WheelNoise | None = None,
) -> DeadReckoning:
    """The classical model driven by the same wheel moves and wheel noise as eq. 4.

    Each move ``(L, R)`` becomes ``D = (L + R) / 2`` and ``alpha = (R - L) / B`` with the
    variances the wheel noise gives them, their correlation dropped as the classical model
    assumes: ``var_D = (k_L^2 |L| + k_R^2 |R|) / 4``, ``var_alpha = (k_L^2 |L| + k_R^2 |R|)
    / B^2``. Moves are taken as given (a rotation then a translation), so the mean differs
    from the exact arc unless the moves are short.

    Returns
    -------
    DeadReckoning
        ``.poses`` (N + 1, 3), ``.covs`` (N + 1, 3, 3).
    """
    dl, dr = as_wheel_log(d_left, d_right)
    b, kl, kr = wheel_model(wheel_base, k_left, k_right, noise)
    pose = as_pose(pose0, "pose0")
    cov = as_cov(cov0, "cov0")
    poses = [pose]
    covs = [cov]
    for left, right in zip(dl, dr, strict=True):
        q = kl * kl * abs(left) + kr * kr * abs(right)
        pose, cov = classical_step(
            pose, cov, 0.5 * (left + right), (right - left) / b, 0.25 * q, q / (b * b)
        )
        poses.append(pose)
        covs.append(cov)
    return DeadReckoning(np.array(poses), np.array(covs))

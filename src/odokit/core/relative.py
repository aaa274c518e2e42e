"""Relative poses between keyframes and their covariance, in the frames a pose graph wants.

Poses are ``[x, y, theta]`` (m, rad), ``theta`` accumulated. The *relative pose* of ``b``
seen from ``a`` is ``[R(theta_a)^T (t_b - t_a), theta_b - theta_a]``: its translation in
the frame of ``a``. Covariances of absolute poses are of world coordinates; the covariance
of a relative pose is of its coordinates in the frame of ``a`` — what
:func:`odokit.dead_reckon` gives for a window started at the origin with ``cov0 = 0``.

A pose graph's between factor (GTSAM's ``BetweenFactorPose2``) scores the error
``Log(z^-1 (T_a^-1 T_b))``: a right perturbation of the measured relative pose ``z``,
tangent ``[x, y, theta]`` in the frame of the *end* of the relative motion. To first order
its covariance is the frame-``a`` covariance rotated by ``-theta_z``
(:func:`between_factor_covariance`); GTSAM's marginal covariance of a pose is likewise in
that pose's body frame, and :func:`body_to_world_covariance` turns it into world
coordinates. The translation needs only a rotation, not the full adjoint, because odokit's
coordinates already keep the heading separate from the translation.

References
----------
R. Smith, M. Self, P. Cheeseman, "Estimating Uncertain Spatial Relationships in
Robotics", 1990 (head-to-tail composition, used in :func:`compose_covariance`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from odokit.core.checks import FloatArray

__all__ = [
    "between_factor_covariance",
    "body_to_world_covariance",
    "compose",
    "compose_covariance",
    "relative_covariance",
    "relative_pose",
    "rotate_covariance",
]


def _rot(theta: FloatArray) -> FloatArray:
    """``diag(R(theta), 1)``, shape (..., 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros((*np.shape(theta), 3, 3))
    out[..., 0, 0], out[..., 0, 1] = c, -s
    out[..., 1, 0], out[..., 1, 1] = s, c
    out[..., 2, 2] = 1.0
    return out


def relative_pose(pose_a: ArrayLike, pose_b: ArrayLike) -> FloatArray:
    """The pose of ``b`` in the frame of ``a``, shape (..., 3).

    Examples
    --------
    >>> np.round(relative_pose([1.0, 0.0, np.pi / 2], [1.0, 2.0, np.pi]), 12).tolist()
    [2.0, 0.0, 1.570796326795]
    """
    a, b = np.asarray(pose_a, dtype=float), np.asarray(pose_b, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    dx, dy = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    out: FloatArray = np.stack([c * dx + s * dy, -s * dx + c * dy, b[..., 2] - a[..., 2]], -1)
    return out


def compose(pose_a: ArrayLike, rel: ArrayLike) -> FloatArray:
    """The world pose reached by moving ``rel`` (in the frame of ``a``) from ``a``."""
    a, r = np.asarray(pose_a, dtype=float), np.asarray(rel, dtype=float)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    out: FloatArray = np.stack(
        [
            a[..., 0] + c * r[..., 0] - s * r[..., 1],
            a[..., 1] + s * r[..., 0] + c * r[..., 1],
            a[..., 2] + r[..., 2],
        ],
        -1,
    )
    return out


def rotate_covariance(cov: ArrayLike, angle: ArrayLike) -> FloatArray:
    """``J cov J^T`` with ``J = diag(R(angle), 1)``: the translation block turned by ``angle``."""
    j = _rot(np.asarray(angle, dtype=float))
    out: FloatArray = j @ np.asarray(cov, dtype=float) @ np.swapaxes(j, -1, -2)
    return out


def between_factor_covariance(rel: ArrayLike, cov_rel: ArrayLike) -> FloatArray:
    """Covariance of a relative pose in GTSAM's between-factor tangent (end frame).

    Parameters
    ----------
    rel : array_like, shape (..., 3)
        The measured relative pose (frame of the first keyframe).
    cov_rel : array_like, shape (..., 3, 3)
        Its covariance in the frame of the first keyframe (``dead_reckon`` of the window
        from the origin).

    Returns
    -------
    ndarray, shape (..., 3, 3)
        The covariance of ``[x, y, theta]`` of ``z^-1 T_rel`` in the frame of the end of
        the relative motion, to first order.
    """
    return rotate_covariance(cov_rel, -np.asarray(rel, dtype=float)[..., 2])


def body_to_world_covariance(pose: ArrayLike, cov_body: ArrayLike) -> FloatArray:
    """A body-frame pose covariance (GTSAM's marginal) in world coordinates, first order."""
    return rotate_covariance(cov_body, np.asarray(pose, dtype=float)[..., 2])


def compose_covariance(
    pose_a: ArrayLike, cov_a: ArrayLike, rel: ArrayLike, cov_rel: ArrayLike
) -> FloatArray:
    """World covariance of ``compose(a, rel)`` with ``a`` and ``rel`` independent.

    ``cov_a`` is of world coordinates, ``cov_rel`` of the relative pose's coordinates in
    the frame of ``a``; head-to-tail composition (Smith, Self & Cheeseman), first order.

    Examples
    --------
    A known start and a relative covariance: the result is that covariance, rotated.

    >>> c = compose_covariance([0, 0, np.pi / 2], np.zeros((3, 3)), [1, 0, 0],
    ...                        np.diag([1.0, 0.0, 0.0]))
    >>> np.round(c, 12).tolist()
    [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]
    """
    a = np.asarray(pose_a, dtype=float)
    b = compose(a, rel)
    j_b_a = np.zeros((*a.shape[:-1], 3, 3))
    j_b_a[..., 0, 0] = j_b_a[..., 1, 1] = j_b_a[..., 2, 2] = 1.0
    j_b_a[..., 0, 2] = -(b[..., 1] - a[..., 1])
    j_b_a[..., 1, 2] = b[..., 0] - a[..., 0]
    ca = np.asarray(cov_a, dtype=float)
    out: FloatArray = j_b_a @ ca @ np.swapaxes(j_b_a, -1, -2) + rotate_covariance(
        cov_rel, a[..., 2]
    )
    return out


def relative_covariance(
    pose_a: ArrayLike, cov_a: ArrayLike, pose_b: ArrayLike, cov_b: ArrayLike
) -> FloatArray:
    """Covariance of ``relative_pose(a, b)`` (frame of ``a``) for independent ``a``, ``b``.

    ``cov_a``, ``cov_b`` are of world coordinates; first order (the Jacobians
    ``J_rel_a``, ``J_rel_b`` of :func:`relative_pose`).
    """
    a = np.asarray(pose_a, dtype=float)
    r = relative_pose(a, pose_b)
    j_rel_b = np.swapaxes(_rot(a[..., 2]), -1, -2)
    j_rel_a = -j_rel_b
    j_rel_a[..., 0, 2] = r[..., 1]
    j_rel_a[..., 1, 2] = -r[..., 0]
    out: FloatArray = j_rel_a @ np.asarray(cov_a, dtype=float) @ np.swapaxes(
        j_rel_a, -1, -2
    ) + j_rel_b @ np.asarray(cov_b, dtype=float) @ np.swapaxes(j_rel_b, -1, -2)
    return out

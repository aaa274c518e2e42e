"""Dead reckoning of a whole encoder log with the covariance history, vectorized.

For samples ``i = 1..N`` with wheel increments ``(d_left[i], d_right[i])``, each an exact
arc (:mod:`odokit.kinematics`), the first-order covariance after sample ``k`` is Kelly's
eq. 9 in discrete form (Chong & Kleeman eq. 23 composed over segments)::

    P_k = T(p_k - p_0) P_0 T(p_k - p_0)^T + sum_{i<=k} T(p_k - p_i) U_i T(p_k - p_i)^T

where ``p_i`` is the position after sample ``i``, ``T(d) = [[1, 0, -d_y], [0, 1, d_x],
[0, 0, 1]]`` is the transition matrix (Kelly's Phi, a function of the end points only)
and ``U_i`` the world-frame motion covariance of arc ``i`` (Chong & Kleeman eq. 25).

Since ``T(a) T(b) = T(a + b)``, the sum is a running sum of ``T(-q_i) U_i T(-q_i)^T``
carried to ``p_k`` by ``T(q_k)``, with ``q = p - r`` for any reference point ``r``. Taken
from the world origin this cancels catastrophically far from it (a 10 km log loses about
eight digits), so the sum is blocked: every block of ``_BLOCK`` samples uses its own start
point as the reference, and the covariances at the block boundaries are themselves the
same problem on the coarser log of block end points, solved recursively. Every running
sum is then over points within one block's extent of its reference, and the result agrees
with a sample-by-sample recursion to rounding (checked in the tests on a 10 km log).
No Python loop runs over samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from odokit._validation import (
    FloatArray,
    as_cov,
    as_finite,
    as_nonnegative_scalar,
    as_pose,
    as_positive_scalar,
)
from odokit.covariance import _sym
from odokit.covariance.chong_kleeman import motion_covariance_body
from odokit.errors import OdokitInputError
from odokit.kinematics import _integrate

__all__ = ["DeadReckoning", "dead_reckon"]

_BLOCK = 256


@dataclass(frozen=True)
class DeadReckoning:
    """Poses and first-order covariances of a dead-reckoned log.

    Attributes
    ----------
    poses : ndarray, shape (N + 1, 3)
        ``[x, y, theta]`` before the first sample and after each sample; ``theta``
        accumulated (not wrapped), rad.
    covs : ndarray, shape (N + 1, 3, 3)
        World-frame covariance of each pose.
    """

    poses: FloatArray
    covs: FloatArray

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


def dead_reckon(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float,
    k_left: float = 0.0,
    k_right: float = 0.0,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
) -> DeadReckoning:
    """Dead-reckon a log of wheel increments, with the covariance after every sample.

    Parameters
    ----------
    d_left, d_right : array_like, shape (N,)
        Distance travelled by each wheel during each sample, m (negative backward).
    wheel_base : float
        Distance between the wheels, m (> 0).
    k_left, k_right : float
        Wheel-noise constants, m^(1/2) (Chong & Kleeman eq. 4; >= 0).
    pose0 : array_like, shape (3,)
        Initial pose ``[x, y, theta]``.
    cov0 : array_like, shape (3, 3), optional
        Initial covariance (symmetric positive semi-definite); zero if omitted.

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
    """
    dl = as_finite(d_left, "d_left", ndim=1)
    dr = as_finite(d_right, "d_right", ndim=1)
    if dl.shape != dr.shape:
        raise OdokitInputError(
            f"Expected `d_left` and `d_right` to have the same length, got {dl.shape[0]} "
            f"and {dr.shape[0]}"
        )
    b = as_positive_scalar(wheel_base, "wheel_base")
    kl = as_nonnegative_scalar(k_left, "k_left")
    kr = as_nonnegative_scalar(k_right, "k_right")
    p0 = as_pose(pose0, "pose0")
    c0 = as_cov(cov0, "cov0")
    poses = _integrate(dl, dr, b, p0)
    if kl == 0.0 and kr == 0.0 and not np.any(c0):
        return DeadReckoning(poses, np.zeros((poses.shape[0], 3, 3)))
    ds = 0.5 * (dl + dr)
    dth = (dr - dl) / b
    body = motion_covariance_body(ds, dth, kl * kl * np.abs(dl), kr * kr * np.abs(dr), b)
    h0 = poses[:-1, 2]
    u = _sym.rotate(body, np.cos(h0), np.sin(h0))
    covs = _sym.to_matrix(_accumulate(poses[:, 0], poses[:, 1], u, _sym.from_matrix(c0)))
    return DeadReckoning(poses, covs)


def _accumulate(x: FloatArray, y: FloatArray, u: _sym.Sym, p0: _sym.Sym) -> _sym.Sym:
    """``P_k`` for ``k = 0..n`` (module docstring); ``x, y`` shape (n+1,), ``u`` (n,)."""
    n = u[0].shape[0]
    if n <= _BLOCK:
        return _one_block(x, y, u, p0)
    nb = -(-n // _BLOCK)
    pad = nb * _BLOCK - n
    # Positions padded with the last point and increments with zeros: no contribution.
    xp = np.concatenate((x, np.full(pad, x[-1])))
    yp = np.concatenate((y, np.full(pad, y[-1])))
    up = tuple(np.concatenate((c, np.zeros(pad))).reshape(nb, _BLOCK) for c in u)
    # Local offsets of each block's points from the block's start point.
    qx = xp[1:].reshape(nb, _BLOCK) - xp[0 : nb * _BLOCK : _BLOCK, None]
    qy = yp[1:].reshape(nb, _BLOCK) - yp[0 : nb * _BLOCK : _BLOCK, None]
    s = tuple(np.cumsum(c, axis=1) for c in _sym.transition(up, -qx, -qy))  # type: ignore[arg-type]
    # Each block, seen from outside, is one increment located at its end point.
    w = _sym.transition(tuple(c[:, -1] for c in s), qx[:, -1], qy[:, -1])  # type: ignore[arg-type]
    ends = np.arange(0, nb * _BLOCK + 1, _BLOCK)
    p_start = _accumulate(xp[ends], yp[ends], w, p0)
    total = tuple(c_s + c_p[:-1, None] for c_s, c_p in zip(s, p_start, strict=True))
    pk = _sym.transition(total, qx, qy)  # type: ignore[arg-type]
    out = tuple(np.concatenate((c0[:1], c.ravel()[:n])) for c0, c in zip(p_start, pk, strict=True))
    return out  # type: ignore[return-value]


def _one_block(x: FloatArray, y: FloatArray, u: _sym.Sym, p0: _sym.Sym) -> _sym.Sym:
    qx = x[1:] - x[0]
    qy = y[1:] - y[0]
    s = tuple(np.cumsum(c) for c in _sym.transition(u, -qx, -qy))
    total = tuple(c_p + c_s for c_p, c_s in zip(p0, s, strict=True))
    pk = _sym.transition(total, qx, qy)  # type: ignore[arg-type]
    return tuple(  # type: ignore[return-value]
        np.concatenate((np.atleast_1d(c0), c)) for c0, c in zip(p0, pk, strict=True)
    )

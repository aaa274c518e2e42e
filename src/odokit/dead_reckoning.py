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
No Python loop runs over samples. With numba installed (``odokit[fast]``), long logs go
to a compiled sample-by-sample recursion instead (:mod:`odokit._kernel`), which computes
the same thing about four times faster.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from odokit._validation import (
    FloatArray,
    as_cov,
    as_pose,
    as_wheel_log,
    as_wheel_model,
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
    *,
    engine: str = "auto",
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
    engine : {"auto", "numpy", "numba"}
        ``"numpy"``: the vectorized blocked sums (module docstring). ``"numba"``: a
        compiled sample-by-sample recursion (optional extra ``odokit[fast]``), about four
        times faster on long logs. ``"auto"`` takes numba for long logs when it is
        installed. Both give the same result to rounding (1e-13 relative, tested).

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
    dl, dr = as_wheel_log(d_left, d_right)
    b, kl, kr = as_wheel_model(wheel_base, k_left, k_right)
    p0 = as_pose(pose0, "pose0")
    c0 = as_cov(cov0, "cov0")
    n = dl.shape[0]
    if _use_kernel(engine, n) and (kl or kr or np.any(c0)):
        from odokit._kernel import dead_reckon_compiled

        return DeadReckoning(
            *dead_reckon_compiled(dl, dr, b, kl, kr, p0, np.array(_sym.from_matrix(c0)))
        )
    poses = _integrate(dl, dr, b, p0)
    if kl == 0.0 and kr == 0.0 and not np.any(c0):
        return DeadReckoning(poses, np.zeros((n + 1, 3, 3)))
    ds = 0.5 * (dl + dr)
    dth = (dr - dl) / b
    body = motion_covariance_body(ds, dth, dl, dr, kl, kr, b)
    h0 = poses[:-1, 2]
    u = np.array(_sym.rotate(body, np.cos(h0), np.sin(h0)))
    # (9, N+1) rows -> an (N+1, 3, 3) view: no transposing copy of the whole history
    return DeadReckoning(poses, accumulate_covariance(poses, u, c0))


_FULL = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])


def accumulate_covariance(poses: FloatArray, u: FloatArray, cov0: FloatArray) -> FloatArray:
    """``P_k`` for k = 0..N from world-frame increments ``u`` (6, N) located at ``poses[1:]``.

    The engine behind :func:`dead_reckon` and :mod:`odokit.covariance.kelly` (blocked
    running sums, module docstring); inputs are trusted. Returns shape (N + 1, 3, 3).
    """
    n = u.shape[1]
    packed = np.empty((6, n + 1))
    packed[:, 0] = _sym.from_matrix(cov0)
    _accumulate(np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1]), u, packed)
    out: FloatArray = packed[_FULL].T.reshape(n + 1, 3, 3)
    return out


# engine="auto": the compiled kernel (numba installed) runs logs of at least
# _KERNEL_ALWAYS samples, where it repays numba's one-off import and load (about 0.4 s)
# even on first use, and logs of at least _KERNEL_WARM samples once numba is loaded.
_KERNEL_ALWAYS = 1_000_000
_KERNEL_WARM = 20_000
ENGINES = ("auto", "numpy", "numba")


def _use_kernel(engine: str, n: int) -> bool:
    if engine not in ENGINES:
        raise OdokitInputError(f"Expected `engine` to be one of {ENGINES}, got {engine!r}")
    if engine == "numpy":
        return False
    have = importlib.util.find_spec("numba") is not None
    if engine == "numba":
        if not have:
            raise OdokitInputError(
                "engine='numba' needs numba: pip install 'odokit[fast]' (or use engine='auto')"
            )
        return True
    if not have:
        return False
    return n >= _KERNEL_ALWAYS or (n >= _KERNEL_WARM and "numba" in sys.modules)


def _accumulate(x: FloatArray, y: FloatArray, u: FloatArray, out: FloatArray) -> None:
    """Fill ``out[:, 1:]`` with ``P_k``, k = 1..n, given ``out[:, 0] = P_0``.

    ``x, y`` shape (n+1,) positions; ``u`` shape (6, n) world-frame increments; ``out``
    shape (6, n+1), the six components of each ``P_k`` (module docstring).
    """
    n = u.shape[1]
    if n <= _BLOCK:
        _one_block(x, y, u, out)
        return
    nb = n // _BLOCK
    m = nb * _BLOCK
    # Local offsets of each full block's points from the block's start point.
    qx = x[1 : m + 1].reshape(nb, _BLOCK) - x[0:m:_BLOCK, None]
    qy = y[1 : m + 1].reshape(nb, _BLOCK) - y[0:m:_BLOCK, None]
    s = u[:, :m].reshape(6, nb, _BLOCK).copy()
    _sym.transition_inplace(s, -qx, -qy)
    np.cumsum(s, axis=2, out=s)
    # Each block, seen from outside, is one increment located at its end point; the
    # boundaries' covariances are the same problem on the coarse log of block ends.
    w = s[:, :, -1].copy()
    _sym.transition_inplace(w, qx[:, -1], qy[:, -1])
    coarse = np.empty((6, nb + 1))
    coarse[:, 0] = out[:, 0]
    _accumulate(x[0 : m + 1 : _BLOCK].copy(), y[0 : m + 1 : _BLOCK].copy(), w, coarse)
    s += coarse[:, :-1, None]
    _sym.transition_inplace(s, qx, qy)
    out[:, 1 : m + 1] = s.reshape(6, m)
    if m < n:  # the last, partial block starts from the last boundary
        _one_block(x[m:], y[m:], u[:, m:], out[:, m:])


def _one_block(x: FloatArray, y: FloatArray, u: FloatArray, out: FloatArray) -> None:
    """One block with its start point as the reference (``out[:, 0]`` holds P_0)."""
    qx = x[1:] - x[0]
    qy = y[1:] - y[0]
    s = out[:, 1:]
    s[...] = u
    _sym.transition_inplace(s, -qx, -qy)
    np.cumsum(s, axis=1, out=s)
    s += out[:, :1]
    _sym.transition_inplace(s, qx, qy)

"""The covariance-history engine: Kelly eq. 9 in discrete form, blocked, and the engine choice.

For samples ``i = 1..N`` with wheel increments ``(d_left[i], d_right[i])``, each an exact
arc (:mod:`odokit.core.kinematics`), the first-order covariance after sample ``k`` is Kelly's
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
A whole log is processed in chunks of ``_CHUNK`` samples that fit in the CPU's cache, each
chunk starting from the pose and covariance the previous one ended with (the recursion
restarted, which is exact): the cost grows linearly with the log's length and the memory
beyond the outputs is a few chunk-sized temporaries. No Python loop runs over samples, only
over chunks. With numba installed (``odokit[fast]``), long logs go to a compiled
sample-by-sample recursion instead (:mod:`odokit.core._kernels`), which computes the same
thing faster.
"""

from __future__ import annotations

import functools
import importlib.util
import sys
from collections.abc import Callable

import numpy as np

from odokit.core import _sym
from odokit.core.checks import FloatArray
from odokit.core.kinematics import integrate_unchecked
from odokit.errors import OdokitInputError

__all__ = [
    "ENGINES",
    "accumulate_covariance",
    "choose_engine",
    "expect_samples",
    "history_in_chunks",
    "use_kernel",
]

_BLOCK = 256
_CHUNK = 8192  # samples per chunk: its ~30 temporaries of 64 kB stay in L2 cache

# ``body_cov(ds, dth, d_left, d_right)``: the motion covariance of arcs in their start
# frames, six components (e.g. Chong & Kleeman eq. 25 with the wheel noise bound in)
BodyCovariance = Callable[[FloatArray, FloatArray, FloatArray, FloatArray], _sym.Sym]

_FULL = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])


def accumulate_covariance(poses: FloatArray, u: FloatArray, cov0: FloatArray) -> FloatArray:
    """``P_k`` for k = 0..N from world-frame increments ``u`` (6, N) located at ``poses[1:]``.

    The engine behind :func:`dead_reckon` and :mod:`odokit.core.kelly.propagation` (blocked
    running sums, module docstring); inputs are trusted. Returns shape (N + 1, 3, 3).
    """
    n = u.shape[1]
    covs = np.empty((n + 1, 3, 3))
    covs[0] = cov0
    flat = covs.reshape(n + 1, 9)
    prev = np.array(_sym.from_matrix(cov0))
    for k0 in range(0, n, _CHUNK):
        k1 = min(k0 + _CHUNK, n)
        prev = _chunk(poses[k0 : k1 + 1], u[:, k0:k1], prev, flat[k0 + 1 : k1 + 1])
    return covs


def history_in_chunks(
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    pose0: FloatArray,
    cov0: FloatArray,
    body_cov: BodyCovariance,
) -> tuple[FloatArray, FloatArray]:
    """Poses (N + 1, 3) and covariances (N + 1, 3, 3) of a wheel log, chunk by chunk.

    Each chunk of ``_CHUNK`` samples is integrated from the pose the previous one ended
    with (the same running sums as one pass, so the poses agree to the last bit), its
    motion covariances ``body_cov`` are rotated into the world frame and accumulated from
    the previous chunk's last covariance. Inputs are trusted.
    """
    n = dl.shape[0]
    poses = np.empty((n + 1, 3))
    covs = np.empty((n + 1, 3, 3))
    poses[0] = pose0
    covs[0] = cov0
    flat = covs.reshape(n + 1, 9)
    prev = np.array(_sym.from_matrix(cov0))
    for k0 in range(0, n, _CHUNK):
        k1 = min(k0 + _CHUNK, n)
        left, right = dl[k0:k1], dr[k0:k1]
        part = integrate_unchecked(left, right, b, poses[k0])
        poses[k0 + 1 : k1 + 1] = part[1:]
        body = body_cov(0.5 * (left + right), (right - left) / b, left, right)
        h0 = part[:-1, 2]
        u = np.array(_sym.rotate(body, np.cos(h0), np.sin(h0)))
        prev = _chunk(part, u, prev, flat[k0 + 1 : k1 + 1])
    return poses, covs


def _chunk(poses: FloatArray, u: FloatArray, prev: FloatArray, out: FloatArray) -> FloatArray:
    """Covariances after each of a chunk's samples into ``out`` (m, 9) from ``prev`` (6,),
    the covariance before it; returns the last one's six components."""
    m = u.shape[1]
    packed = np.empty((6, m + 1))
    packed[:, 0] = prev
    _accumulate(np.ascontiguousarray(poses[:, 0]), np.ascontiguousarray(poses[:, 1]), u, packed)
    out[...] = packed[_FULL, 1:].T
    last: FloatArray = packed[:, m].copy()
    return last


# engine="auto": the compiled kernel (numba installed) runs logs of at least
# _KERNEL_ALWAYS samples, and logs of at least _KERNEL_WARM samples once numba is loaded
# (a caller feeding a long log in chunks announces it with expect_samples). Measured
# (docs/performance.md): the kernel saves about 0.2 us a sample over the chunked numpy
# engine; numba's import and cache load cost 0.3-0.8 s (more on a loaded machine), repaid
# from about 4e6 samples. Its first compilation (~3 s, once per installation) is not.
_KERNEL_ALWAYS = 4_000_000
_KERNEL_WARM = 20_000
ENGINES = ("auto", "numpy", "numba")


@functools.cache
def have_numba() -> bool:
    """Whether numba is installed (looked up once: a lookup costs a file-system search, and
    a calibration dead-reckons tens of thousands of windows)."""
    return importlib.util.find_spec("numba") is not None


def check_engine(engine: str) -> bool:
    """Validate ``engine`` (one of :data:`ENGINES`); return whether numba is installed.

    ``engine="numba"`` without numba is an error. The one place engine names are checked,
    for the covariance history and for :func:`odokit.core.montecarlo.simulate`.
    """
    if engine not in ENGINES:
        raise OdokitInputError(f"Expected `engine` to be one of {ENGINES}, got {engine!r}")
    have = have_numba()
    if engine == "numba" and not have:
        raise OdokitInputError(
            "engine='numba' needs numba: pip install 'odokit[fast]' (or use engine='auto')"
        )
    return have


def use_kernel(engine: str, n: int) -> bool:
    """Whether the covariance history of ``n`` samples runs on the compiled kernel.

    ``"auto"`` takes the kernel for logs of at least ``_KERNEL_ALWAYS`` samples, or
    ``_KERNEL_WARM`` once numba is loaded (its import is then paid already).
    """
    have = check_engine(engine)
    if engine != "auto":
        return engine == "numba"
    return have and (n >= _KERNEL_ALWAYS or (n >= _KERNEL_WARM and "numba" in sys.modules))


def expect_samples(n: int) -> None:
    """Announce about ``n`` samples to come in calls of any size (a long log read in chunks).

    ``engine="auto"`` decides per call; a caller that feeds a long log in chunks of
    ``_KERNEL_WARM`` or more (the CLI: 10^5 rows) announces its total here, and at
    ``_KERNEL_ALWAYS`` or more numba is loaded now so that every chunk runs compiled.
    """
    if n >= _KERNEL_ALWAYS and have_numba():
        import odokit.core._kernels  # noqa: F401  (numba's import and cache load, once)


def choose_engine(samples: int) -> str:
    """The engine for a log of about ``samples`` samples fed in chunks (a file read chunk by
    chunk, :func:`odokit.io.log_odometry.dead_reckon_log`), chosen once, before the first.

    A long log (:func:`expect_samples`: ``_KERNEL_ALWAYS`` samples or more, numba
    installed) loads numba now and gets ``"auto"``, so that every chunk of ``_KERNEL_WARM``
    samples or more runs compiled; so does any log once numba is loaded already. Any other
    log gets ``"numpy"``: something that loads numba later (the compiled formatting of a
    long output) must not switch its chunks to the compiled engine halfway.

    >>> choose_engine(100) in ("numpy", "auto")
    True
    """
    expect_samples(samples)
    return "auto" if "numba" in sys.modules else "numpy"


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

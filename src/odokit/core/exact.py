"""Exact mean and covariance of the pose under the continuous wheel-noise model.

No linearization. The pose is written with a complex position ``Z = x + i y`` and the
heading ``T`` (Gaussian: a sum of independent Gaussian turns). Composing two independent
motions, the second seen from the first's end, ``Z = Z_a + exp(i T_a) Z_b``,
``T = T_a + T_b``, maps a small set of *central* moments of each part to those of the
whole exactly (``d = Z - E[Z]``, ``u = T - E[T]``)::

    Mz = E[Z], Mt = E[T], Vt = Var T,
    Czc = E[d conj(d)], Czz = E[d^2], Czt = E[d u], A1 = E[d e^{-iT}], A2 = E[d e^{iT}]

(the rules are in :func:`_compose`; for instance ``Mz = Mz_a + E[e^{iT_a}] Mz_b`` and
``Czc = Czc_a + 2 Re(conj(Mz_b) A1_a) + |Mz_b|^2 (1 - |E[e^{iT_a}]|^2) + Czc_b``). Only
deviations enter, never raw second moments minus a product of means, so nothing cancels
on long paths, for tiny noise or far from the origin; positions are relative to the start
pose, which is added back at the end. A move is split into ``2**levels`` equal
partitions; one partition's moments are Gaussian expectations of its exact arc (wheel
errors of variance ``k^2 |d|``, Chong & Kleeman eq. 4) evaluated by Gauss-Hermite
quadrature, whose error is far below rounding for a partition this small; ``levels``
doublings then give the move. As ``levels`` grows this converges (as ``2**-levels``) to
the continuous model the Monte Carlo converges to; the result is Richardson's
extrapolation of ``levels`` and ``levels - 1``, projected on the positive semi-definite
matrices when the extrapolation leaves them (never farther from the truth), and carries
the difference of the two and the projection's move as a (conservative) error bound. The
initial pose is ``N(pose0, cov0)``, whose moments are exact (Gaussian integration by
parts: ``E[d g(T)] = Cov(Z, T) E[g'(T)]``).

World-frame covariance; ``theta`` accumulated (its mean is exact: the heading is Gaussian).
With numba installed (``odokit[fast]``) the same moments can be computed by a compiled
loop (:mod:`odokit.core._exact_kernels`, ``engine``), which agrees with this module's numpy
path to rounding; the Richardson step, the projection and the error estimate are shared.
"""

from __future__ import annotations

import cmath
import math
import sys
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from odokit.core._noise_args import RobotNoise, wheel_only
from odokit.core._special import sinc
from odokit.core.checks import (
    FloatArray,
    as_cov,
    as_pose,
    as_wheel_log,
    finite_result,
    named,
    overflow_guard,
)
from odokit.core.chong_kleeman import COV_GROWTH, WHEEL_NAMES
from odokit.core.engine import check_engine
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

__all__ = ["ExactMoments", "exact_moments"]

_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(9)  # probabilists' Hermite, weight e^-x^2/2
_GH_W = _GH_W / np.sqrt(2 * np.pi)
_GH_W2 = np.outer(_GH_W, _GH_W)  # the product rule's weights
_GL_S, _GL_W = np.polynomial.legendre.leggauss(12)  # on [0, 1]: chords' deviations
_GL_S, _GL_W = 0.5 * (_GL_S + 1.0), 0.5 * _GL_W

# engine="auto" (numba installed): compiled once its module is loaded, else for paths of at
# least _COMPILED_WARM moves once numba is imported, or _COMPILED_ALWAYS moves in any case.
# Measured (benchmarks/bench_exact.py, 2 shared cores): the numpy path costs 0.65-1.4 ms a
# move, the compiled one about 20 us; numba's import costs about 0.2 s and the kernels'
# import and cache load 0.25-0.35 s more, repaid from 350-750 moves (200-450 with numba
# imported already). Their first compilation (about 5 s, once per installation) is not.
_COMPILED_ALWAYS = 500
_COMPILED_WARM = 250
_KERNEL_MODULE = "odokit.core._exact_kernels"


@dataclass(frozen=True)
class ExactMoments:
    """Exact mean pose (3,) and covariance (3, 3), with the discretization error estimate.

    ``pose`` is the expected pose ``E[x, y, theta]``, not the noise-free end pose.
    """

    pose: FloatArray
    cov: FloatArray
    error: float  # max |difference| to the result with half the partitions, relative


class _Part(NamedTuple):
    """Central moments of one motion (module docstring); ``d = Z - E[Z]``, ``u = T - E[T]``."""

    mz: complex  # E[Z]
    mt: float  # E[T]
    vt: float  # Var T (T is Gaussian)
    czc: float  # E[d conj(d)]
    czz: complex  # E[d^2]
    czt: complex  # E[d u]
    a1: complex  # E[d e^{-iT}]
    a2: complex  # E[d e^{iT}]


def _heading_terms(mt: float, vt: float) -> tuple[complex, complex, float, complex]:
    """``E[e^{iT}]``, ``E[e^{2iT}]``, ``1 - |E[e^{iT}]|^2`` and ``E[e^{2iT}] - E[e^{iT}]^2``
    of a Gaussian heading, the last two by ``expm1`` (no cancellation for tiny ``vt``)."""
    e1 = cmath.exp(complex(-vt / 2, mt))
    e2 = cmath.exp(complex(-2 * vt, 2 * mt))
    em = math.expm1(-vt)
    return e1, e2, -em, cmath.exp(complex(-vt, 2 * mt)) * em


def _compose(a: _Part, b: _Part) -> _Part:
    """Central moments of ``a`` followed by ``b`` (independent; ``b`` in ``a``'s end frame).

    ``Z - E[Z] = W + e^{iT_a} d_b`` with ``W = d_a + (e^{iT_a} - E[e^{iT_a}]) E[Z_b]``, the
    two terms uncorrelated; every line is a covariance of deviations (nothing cancels that
    the distribution itself does not cancel).
    """
    e1, e2, v1, d2 = _heading_terms(a.mt, a.vt)
    f1 = cmath.exp(complex(-b.vt / 2, b.mt))
    m = b.mz
    return _Part(
        mz=a.mz + e1 * m,
        mt=a.mt + b.mt,
        vt=a.vt + b.vt,
        czc=a.czc + 2 * (m.conjugate() * a.a1).real + abs(m) ** 2 * v1 + b.czc,
        czz=a.czz + 2 * m * a.a2 + m * m * d2 + e2 * b.czz,
        czt=a.czt + m * 1j * a.vt * e1 + e1 * b.czt,  # Stein: E[u e^{iT}] = i Var(T) E[e^{iT}]
        a1=f1.conjugate() * (a.a1 + m * v1) + b.a1,
        a2=f1 * (a.a2 + m * d2) + e2 * b.a2,
    )


def _chord_deviation(a: float, du: FloatArray, f: FloatArray) -> FloatArray:
    """``f(a + du) - f(a)`` without cancellation, ``f(t) = (e^{it} - 1) / (it)``; ``f`` is
    ``f(a + du)``. For ``|a| <= 1`` by Gauss-Legendre of
    ``int_0^1 e^{ias} 2i sin(du s / 2) e^{i du s / 2} ds`` (12 nodes: exact to rounding for
    arguments of a few radians), else by ``(e^{ia} (e^{i du} - 1) - i du f(a)) / (i t)``,
    whose two terms are of the size of the result (no cancellation once ``|a| > 1``), and
    directly where ``|t| < 1/2`` (then ``|du| > 1/2``: nothing to lose)."""
    if abs(a) <= 1.0:
        sl = _GL_S[:, None, None]
        out: FloatArray = np.asarray(
            np.tensordot(
                _GL_W, np.exp(1j * (a + 0.5 * du) * sl) * 2j * np.sin(0.5 * du * sl), axes=1
            )
        )  # complex, as the other branches (FloatArray: the module's one array alias)
        return out
    fa = complex(sinc(np.array(0.5 * a)) * np.exp(0.5j * a))
    t = a + du
    with np.errstate(divide="ignore", invalid="ignore"):
        closed = (np.exp(1j * a) * 2j * np.sin(0.5 * du) * np.exp(0.5j * du) - 1j * du * fa) / (
            1j * t
        )
    return np.where(np.abs(t) < 0.5, f - fa, closed)


def _partition(ds: float, a: float, q: FloatArray) -> _Part:
    """Moments of one exact arc whose (length, turn) is Gaussian: mean (ds, a), cov q.

    The arc's chord is ``Z = d f(t)`` with ``f(t) = sinc(t / 2) e^{it/2} = int_0^1 e^{its}
    ds``. The deviations from the nominal arc are computed directly, never as a difference
    of nearby chords (which would keep only ``eps / sigma`` of their digits):
    ``Z - ds f(a) = (d - ds) f(t) + ds (f(t) - f(a))`` with
    ``f(t) - f(a) = int_0^1 e^{ias} 2i sin(u s / 2) e^{ius/2} ds`` (``u = t - a``) by
    Gauss-Legendre quadrature (exact to rounding for ``|t|`` of a partition).
    """
    lam, vec = np.linalg.eigh(q)
    sq = vec * np.sqrt(np.clip(lam, 0.0, None))
    u, v = np.meshgrid(_GH_X, _GH_X, indexing="ij")
    w = _GH_W2
    dd = sq[0, 0] * u + sq[0, 1] * v  # d - ds
    du = sq[1, 0] * u + sq[1, 1] * v  # t - a
    t = a + du
    f = sinc(0.5 * t) * np.exp(0.5j * t)
    g = _chord_deviation(a, du, f)
    dz = dd * f + ds * g  # Z minus the nominal chord ds f(a), nothing cancels
    mdz = complex(np.sum(w * dz)) / float(np.sum(w))
    dz = dz - mdz  # deviations from the mean: the covariances are weighted Gram sums
    # E[d e^{+-iT}] = E[d (e^{+-iT} - e^{+-ia})] (E[d] = 0): the factor's deviation, not
    # e^{+-iT} itself, which would leave the sum eps / sigma of its digits
    de = np.exp(1j * a) * 2j * np.sin(0.5 * du) * np.exp(0.5j * du)  # e^{iT} - e^{ia}
    return _Part(
        mz=complex(ds * sinc(np.array(0.5 * a)) * np.exp(0.5j * a)) + mdz,
        mt=a,
        vt=float(max(q[1, 1], 0.0)),
        czc=float(np.sum(w * (dz * np.conj(dz)).real)),
        czz=complex(np.sum(w * dz * dz)),
        czt=complex(np.sum(w * dz * du)),
        a1=complex(np.sum(w * dz * np.conj(de))),
        a2=complex(np.sum(w * dz * de)),
    )


def _initial(theta: float, cov: FloatArray) -> _Part:
    """Moments of a Gaussian pose at the origin of position, heading ``theta`` (exact)."""
    vt = float(cov[2, 2])
    czt = complex(cov[0, 2], cov[1, 2])  # Cov(Z, T)
    e1 = cmath.exp(complex(-vt / 2, theta))
    return _Part(
        mz=0j,
        mt=theta,
        vt=vt,
        czc=float(cov[0, 0] + cov[1, 1]),
        czz=complex(cov[0, 0] - cov[1, 1], 2 * cov[0, 1]),
        czt=czt,
        a1=-1j * czt * e1.conjugate(),  # Stein: E[d g(T)] = Cov(Z, T) E[g'(T)]
        a2=1j * czt * e1,
    )


def _moments_of(m: _Part, p0: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Mean (the start position added back) and covariance from central moments."""
    sxx = 0.5 * (m.czc + m.czz.real)
    syy = 0.5 * (m.czc - m.czz.real)
    sxy = 0.5 * m.czz.imag
    mean = np.array([p0[0] + m.mz.real, p0[1] + m.mz.imag, m.mt])
    cov = np.array(
        [
            [sxx, sxy, m.czt.real],
            [sxy, syy, m.czt.imag],
            [m.czt.real, m.czt.imag, m.vt],
        ]
    )
    return mean, cov


def _path(
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    kl: float,
    kr: float,
    p0: FloatArray,
    c0: FloatArray,
    levels: int,
) -> tuple[FloatArray, FloatArray]:
    # Positions relative to the start (added back at the end): nothing scales with the
    # distance from the world origin (UTM coordinates lose no digits).
    m = _initial(float(p0[2]), c0)
    n = 2.0**levels
    for left, right in zip(dl, dr, strict=True):
        ql, qr = kl * kl * abs(left) / n, kr * kr * abs(right) / n  # Chong & Kleeman eq. 4
        q = np.array(
            [[(ql + qr) / 4, (qr - ql) / (2 * b)], [(qr - ql) / (2 * b), (ql + qr) / (b * b)]]
        )
        seg = _partition(0.5 * (left + right) / n, (right - left) / (b * n), q)
        for _ in range(levels):
            seg = _compose(seg, seg)
        m = _compose(m, seg)
    return _moments_of(m, p0)


def exact_moments(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float | DiffDrive,
    k_left: float = 0.0,
    k_right: float = 0.0,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    *,
    noise: RobotNoise = None,
    levels: int | None = None,
    engine: str = "auto",
) -> ExactMoments:
    """Exact mean and covariance of the end pose after the moves (module docstring).

    Parameters as :func:`odokit.dead_reckon`; ``levels``: each move in ``2**levels``
    partitions, 18 by default (error estimate about 1e-6 relative; central moments do not
    lose digits as the partitions shrink, so more is never worse). The covariance is
    symmetric positive semi-definite; a result that overflows float64 raises
    :class:`OdokitInputError` naming the inputs. The model is eq. 4's: a nonzero
    SlipNoise in ``noise`` is refused (``OdokitInputError``). ``engine``: ``"numpy"``,
    ``"numba"`` (the compiled loop, needs numba; results equal to rounding) or ``"auto"``
    (compiled for long paths, or once the compiled module is loaded; module comment), as
    :func:`odokit.dead_reckon`'s.

    Examples
    --------
    Chong & Kleeman Table 7 (II): first order says std x = 1.5223 m; exactly it is 1.0999
    (the paper's simulation: 1.1008):

    >>> r = exact_moments([15.0], [10.0], 0.4, 0.1, 0.1)
    >>> round(float(np.sqrt(r.cov[0, 0])), 4)
    1.0999
    """
    dl, dr = as_wheel_log(d_left, d_right)
    b, kl, kr = wheel_only(wheel_base, k_left, k_right, noise, "exact_moments")
    p0 = as_pose(pose0, "pose0")
    c0 = as_cov(cov0, "cov0")
    if levels is not None and (
        isinstance(levels, bool)
        or not isinstance(levels, int | np.integer)
        or not 2 <= levels <= 40
    ):
        raise OdokitInputError(f"Expected `levels` in 2..40, got {levels!r}")
    lv = 18 if levels is None else int(levels)
    compiled = _use_compiled(engine, dl.shape[0])
    _check_spread(dl, dr, b, kl, kr, lv)
    with overflow_guard():
        r = _extrapolated(dl, dr, b, kl, kr, p0, c0, lv, compiled)
    finite_result(r.pose, "mean pose", "`pose0`, `d_left`, `d_right` and `wheel_base`")
    finite_result(r.cov, "covariance", named(*WHEEL_NAMES, "cov0"), COV_GROWTH)
    return r


def _use_compiled(engine: str, n: int) -> bool:
    """Whether ``n`` moves run on the compiled loop (``engine``: :data:`engine.ENGINES`)."""
    have = check_engine(engine)
    if engine != "auto":
        return engine == "numba"
    if not have:
        return False
    if _KERNEL_MODULE in sys.modules:
        return True
    return n >= _COMPILED_ALWAYS or (n >= _COMPILED_WARM and "numba" in sys.modules)


def _check_spread(
    dl: FloatArray, dr: FloatArray, b: float, kl: float, kr: float, levels: int
) -> None:
    """Refuse moves whose partitions are not small: the 9-point Gauss-Hermite rule of one
    partition is exact to rounding while its heading standard deviation is at most 0.5 rad
    (its error is about sigma^18 / 18!, 6e-22 at 0.5), i.e. a move's at most
    ``0.5 * 2**(levels / 2)`` rad (256 rad at the default 18 levels)."""
    limit = 0.5 * 2.0 ** (levels / 2)
    with overflow_guard():
        sigma = np.sqrt((kl * kl * np.abs(dl) + kr * kr * np.abs(dr)) / (b * b))
    bad = np.flatnonzero(~(sigma <= limit))
    if bad.size:
        i = int(bad[0])
        raise OdokitInputError(
            f"Expected `k_left`, `k_right`, `d_left`, `d_right` and `wheel_base` to give each "
            f"move a heading standard deviation of at most {limit:.3g} rad for the exact "
            f"model, got {sigma[i]:.3g} rad on move {i}"
        )


def _extrapolated(
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    kl: float,
    kr: float,
    p0: FloatArray,
    c0: FloatArray,
    levels: int,
    compiled: bool = False,
) -> ExactMoments:
    # The partition model converges as 1 / 2**levels: Richardson's extrapolation from
    # levels and levels - 1 removes that term; their difference bounds what is left.
    if compiled:
        from odokit.core._exact_kernels import exact_paths

        rules = (_GH_X, _GH_W2, _GL_S, _GL_W)
        mean1, cov1, mean2, cov2 = exact_paths(dl, dr, b, kl, kr, p0, c0, levels, rules)
    else:
        mean1, cov1 = _path(dl, dr, b, kl, kr, p0, c0, levels)
        mean2, cov2 = _path(dl, dr, b, kl, kr, p0, c0, levels - 1)
    mean, cov = 2 * mean1 - mean2, 2 * cov1 - cov2
    cov = 0.5 * (cov + cov.T)
    # 2 C1 - C2 need not be PSD where C1 and C2 are (a near-singular covariance whose
    # smallest eigenvalue is below the discretization error). Its projection on the PSD
    # cone is never farther from the true (PSD) covariance (projection on a convex set),
    # and moves it by at most |C1 - C2|'s order (C1 itself is PSD); the move is counted in
    # the error estimate.
    psd = _psd_projection(cov)
    scale = max(float(np.abs(psd).max()), 1e-300)
    move = 0.0 if psd is cov else float(np.abs(psd - cov).max())
    # the mean's error relative to the displacement or the spread, whichever is larger (not
    # to the distance from the origin): for a move far smaller than its own noise the
    # displacement is no scale at all
    spread = math.sqrt(float(np.abs(psd.diagonal()).max()))
    span = max(float(np.abs(mean1[:2] - p0[:2]).max()), spread, 1e-300)
    err = max(
        float(np.abs(cov1 - cov2).max()) / scale,
        move / scale,
        float(np.abs(mean1 - mean2).max()) / span,
    )
    return ExactMoments(mean, psd, err)


def _psd_projection(c: FloatArray) -> FloatArray:
    """The nearest (Frobenius) PSD matrix: negative eigenvalues set to 0; ``c`` itself when
    it is PSD already (bit for bit), and when it overflowed (``exact_moments`` refuses it)."""
    if not np.isfinite(c).all():
        return c
    lam, vec = np.linalg.eigh(c)
    if lam.min() >= 0.0:
        return c
    out: FloatArray = (vec * np.clip(lam, 0.0, None)) @ vec.T
    return 0.5 * (out + out.T)

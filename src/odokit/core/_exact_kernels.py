"""Compiled exact moments (optional: needs numba).

Imported only when :func:`odokit.core.exact.exact_moments` runs compiled (its ``engine``
argument). It computes what the numpy path of :mod:`odokit.core.exact` computes, move by
move: the central moments of one partition by the same Gauss-Hermite (9 x 9) and
Gauss-Legendre (12) rules, ``levels`` doublings, the composition with the moments so far,
for ``levels`` and ``levels - 1`` in one call; the Richardson step, the PSD projection and
the error estimate stay in :mod:`odokit.core.exact` (shared by both paths). Positions are
relative to the start, which is added back at the end, as there.

One difference in the arithmetic, not in the maths: the chord deviation's
``e^{i du s / 2}`` at the 81 nodes ``du = sq10 x_i + sq11 x_j`` is the product of the 9 + 9
factors ``e^{i sq10 x_i s / 2}`` and ``e^{i sq11 x_j s / 2}`` (18 complex exponentials per
Gauss-Legendre node instead of 81). Its error is a few ulp of the partition's spread, the
order of the rounding of ``du`` itself, so the results agree with the numpy path to
rounding (checked to 1e-12 in tests/core/test_exact_compiled.py).
"""

from __future__ import annotations

import cmath
import math

import numpy as np
from numba import njit

from odokit.core._special import SINC_COEFFICIENTS
from odokit.core.checks import FloatArray

__all__ = ["exact_paths"]


@njit(cache=True, inline="always")
def _sinc(h, sinc_c):  # type: ignore[no-untyped-def]
    """``sin(h) / h`` as :func:`odokit.core._special.sinc` (series below 1)."""
    if abs(h) < 1.0:
        h2 = h * h
        out = sinc_c[sinc_c.shape[0] - 1]
        for t in range(sinc_c.shape[0] - 2, -1, -1):
            out = out * h2 + sinc_c[t]
        return out
    return math.sin(h) / h


@njit(cache=True)
def _sqrt2(q00, q01, q11):  # type: ignore[no-untyped-def]
    """``vec * sqrt(max(lam, 0))`` of the symmetric 2 x 2 ``q`` (as ``numpy.linalg.eigh``,
    up to the order and signs of the columns, which the symmetric product rule ignores)."""
    if q01 == 0.0:
        return math.sqrt(max(q00, 0.0)), 0.0, 0.0, math.sqrt(max(q11, 0.0))
    half = 0.5 * (q00 - q11)
    d = math.hypot(half, q01)
    big = 0.5 * (q00 + q11) + d
    small = (q00 * q11 - q01 * q01) / big if big > 0.0 else 0.0
    # eigenvector of the larger eigenvalue: (d + |half|, +-q01) along the larger diagonal
    if half >= 0.0:
        ex, ey = half + d, q01
    else:
        ex, ey = q01, d - half
    nrm = math.hypot(ex, ey)
    ex, ey = ex / nrm, ey / nrm
    sb = math.sqrt(max(big, 0.0))
    ss = math.sqrt(max(small, 0.0))
    return ex * sb, -ey * ss, ey * sb, ex * ss


@njit(cache=True)
def _chords(ds, a, dd, du, s10, s11, gh_x, gl_s, gl_w, sinc_c, dz, f, pr):  # type: ignore[no-untyped-def]
    """``dz = Z - ds f(a)`` at the 9 x 9 nodes (``exact._partition``), ``f`` the chords."""
    n = dd.shape[0]
    fa = _sinc(0.5 * a, sinc_c) * cmath.exp(0.5j * a)
    for i in range(n):
        for j in range(n):
            t = a + du[i, j]
            f[i, j] = _sinc(0.5 * t, sinc_c) * cmath.exp(0.5j * t)
    if abs(a) <= 1.0:  # Gauss-Legendre of int_0^1 e^{ias} 2i sin(du s / 2) e^{i du s / 2}
        dz[:, :] = 0.0  # accumulates f(a + du) - f(a) first
        for k in range(gl_s.shape[0]):
            s = gl_s[k]
            ea = gl_w[k] * cmath.exp(1j * a * s) * 2j
            for i in range(n):  # du[i, j] = s10 x_i + s11 x_j: e^{i du s/2} = p_i r_j
                pr[0, i] = cmath.exp(0.5j * s * (s10 * gh_x[i]))
                pr[1, i] = cmath.exp(0.5j * s * (s11 * gh_x[i]))
            for i in range(n):
                for j in range(n):
                    e = pr[0, i] * pr[1, j]
                    dz[i, j] += ea * e.imag * e
        for i in range(n):
            for j in range(n):
                dz[i, j] = dd[i, j] * f[i, j] + ds * dz[i, j]
        return
    ea = cmath.exp(1j * a)
    for i in range(n):
        for j in range(n):
            x = du[i, j]
            t = a + x
            if abs(t) < 0.5:
                g = f[i, j] - fa
            else:
                g = (ea * 2j * math.sin(0.5 * x) * cmath.exp(0.5j * x) - 1j * x * fa) / (1j * t)
            dz[i, j] = dd[i, j] * f[i, j] + ds * g


@njit(cache=True)
def _partition(ds, a, q00, q01, q11, gh_x, w, gl_s, gl_w, sinc_c, dd, du, dz, f, pr):  # type: ignore[no-untyped-def]
    """Central moments of one exact arc with Gaussian (length, turn): ``exact._partition``."""
    n = gh_x.shape[0]
    s00, s01, s10, s11 = _sqrt2(q00, q01, q11)
    for i in range(n):
        for j in range(n):
            dd[i, j] = s00 * gh_x[i] + s01 * gh_x[j]
            du[i, j] = s10 * gh_x[i] + s11 * gh_x[j]
    _chords(ds, a, dd, du, s10, s11, gh_x, gl_s, gl_w, sinc_c, dz, f, pr)
    mdz = 0j
    wsum = 0.0
    for i in range(n):
        for j in range(n):
            mdz += w[i, j] * dz[i, j]
            wsum += w[i, j]
    mdz /= wsum
    ea = cmath.exp(1j * a)
    czc = 0.0
    czz = czt = a1 = a2 = 0j
    for i in range(n):
        for j in range(n):
            z = dz[i, j] - mdz
            wz = w[i, j] * z
            x = du[i, j]  # e^{iT} - e^{ia}, as in exact._partition
            de = ea * 2j * math.sin(0.5 * x) * cmath.exp(0.5j * x)
            czc += w[i, j] * (z.real * z.real + z.imag * z.imag)
            czz += wz * z
            czt += wz * du[i, j]
            a1 += wz * de.conjugate()
            a2 += wz * de
    mz = ds * _sinc(0.5 * a, sinc_c) * cmath.exp(0.5j * a) + mdz
    return mz, a, max(q11, 0.0), czc, czz, czt, a1, a2


@njit(cache=True)
def _compose(a, b):  # type: ignore[no-untyped-def]
    """``exact._compose``: moments of ``a`` followed by ``b`` (8-tuples, same order)."""
    amz, amt, avt, aczc, aczz, aczt, aa1, aa2 = a
    bmz, bmt, bvt, bczc, bczz, bczt, ba1, ba2 = b
    e1 = cmath.exp(complex(-avt / 2, amt))
    e2 = cmath.exp(complex(-2 * avt, 2 * amt))
    em = math.expm1(-avt)
    v1 = -em
    d2 = cmath.exp(complex(-avt, 2 * amt)) * em
    f1 = cmath.exp(complex(-bvt / 2, bmt))
    m = bmz
    am = abs(m)
    return (
        amz + e1 * m,
        amt + bmt,
        avt + bvt,
        aczc + 2 * (m.conjugate() * aa1).real + am * am * v1 + bczc,
        aczz + 2 * m * aa2 + m * m * d2 + e2 * bczz,
        aczt + m * 1j * avt * e1 + e1 * bczt,
        f1.conjugate() * (aa1 + m * v1) + ba1,
        f1 * (aa2 + m * d2) + e2 * ba2,
    )


@njit(cache=True)
def _initial(theta, c0):  # type: ignore[no-untyped-def]
    """``exact._initial``: a Gaussian pose at the origin of position, heading ``theta``."""
    vt = c0[2, 2]
    czt = complex(c0[0, 2], c0[1, 2])
    e1 = cmath.exp(complex(-vt / 2, theta))
    czz = complex(c0[0, 0] - c0[1, 1], 2 * c0[0, 1])
    return 0j, theta, vt, c0[0, 0] + c0[1, 1], czz, czt, -1j * czt * e1.conjugate(), 1j * czt * e1


@njit(cache=True)
def _store(m, p0, mean, cov):  # type: ignore[no-untyped-def]
    """``exact._moments_of`` into ``mean`` (3,) and ``cov`` (3, 3)."""
    mz, mt, vt, czc, czz, czt = m[0], m[1], m[2], m[3], m[4], m[5]
    mean[0] = p0[0] + mz.real
    mean[1] = p0[1] + mz.imag
    mean[2] = mt
    cov[0, 0] = 0.5 * (czc + czz.real)
    cov[1, 1] = 0.5 * (czc - czz.real)
    cov[0, 1] = cov[1, 0] = 0.5 * czz.imag
    cov[0, 2] = cov[2, 0] = czt.real
    cov[1, 2] = cov[2, 1] = czt.imag
    cov[2, 2] = vt


@njit(cache=True)
def _path(dl, dr, b, kl, kr, p0, c0, levels, rules, sinc_c, work, mean, cov):  # type: ignore[no-untyped-def]
    """``exact._path``: every move's partition, ``levels`` doublings, composed in turn."""
    gh_x, w, gl_s, gl_w = rules
    dd, du, dz, f, pr = work
    m = _initial(p0[2], c0)
    parts = 2.0**levels
    for i in range(dl.shape[0]):
        ql = kl * kl * abs(dl[i]) / parts
        qr = kr * kr * abs(dr[i]) / parts
        q00, q01, q11 = (ql + qr) / 4, (qr - ql) / (2 * b), (ql + qr) / (b * b)
        ds = 0.5 * (dl[i] + dr[i]) / parts
        a = (dr[i] - dl[i]) / (b * parts)
        seg = _partition(ds, a, q00, q01, q11, gh_x, w, gl_s, gl_w, sinc_c, dd, du, dz, f, pr)
        for _ in range(levels):
            seg = _compose(seg, seg)
        m = _compose(m, seg)
    _store(m, p0, mean, cov)


@njit(cache=True)
def _paths(dl, dr, b, kl, kr, p0, c0, levels, gh_x, w, gl_s, gl_w, sinc_c, means, covs):  # type: ignore[no-untyped-def]
    """:func:`_path` at ``levels`` and ``levels - 1`` into ``means[k]``, ``covs[k]``."""
    n = gh_x.shape[0]
    work = (
        np.empty((n, n)),
        np.empty((n, n)),
        np.empty((n, n), dtype=np.complex128),
        np.empty((n, n), dtype=np.complex128),
        np.empty((2, n), dtype=np.complex128),
    )
    rules = (gh_x, w, gl_s, gl_w)
    for k in range(2):
        _path(dl, dr, b, kl, kr, p0, c0, levels - k, rules, sinc_c, work, means[k], covs[k])


def exact_paths(
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    kl: float,
    kr: float,
    p0: FloatArray,
    c0: FloatArray,
    levels: int,
    rules: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Mean and covariance at ``levels`` and ``levels - 1`` for validated inputs;
    ``rules``: the Gauss-Hermite nodes and the 9 x 9 product weights, the Gauss-Legendre
    nodes and weights on [0, 1] (those of :mod:`odokit.core.exact`)."""
    gh_x, w, gl_s, gl_w = rules
    means = np.empty((2, 3))
    covs = np.empty((2, 3, 3))
    _paths(
        np.ascontiguousarray(dl, dtype=np.float64),
        np.ascontiguousarray(dr, dtype=np.float64),
        float(b),
        float(kl),
        float(kr),
        np.ascontiguousarray(p0, dtype=np.float64),
        np.ascontiguousarray(c0, dtype=np.float64),
        int(levels),
        gh_x,
        w,
        gl_s,
        gl_w,
        SINC_COEFFICIENTS,
        means,
        covs,
    )
    return means[0], covs[0], means[1], covs[1]

"""Compiled covariance recursion for long logs (optional: needs numba).

Imported only when :func:`odokit.dead_reckon` runs on a log long enough to repay numba's
import (about 0.3 s) and, on the very first run, its compilation (cached on disk after
that). It computes exactly what the numpy path of :mod:`odokit.core.dead_reckoning` computes:
the same arc moments (same series length, same closed forms, taken from the tables of
:mod:`odokit.core._moments`), the same world-frame motion covariance, then the
recursion ``P_i = T(p_i - p_{i-1}) P_{i-1} T^T + U_i`` sample by sample. Sequential
composition uses only local differences, so it needs no blocking to stay accurate. Poses are
composed in the same loop; they agree with :func:`odokit.core.kinematics.integrate` to the last
bit or two (libm's and numpy's sines may differ by an ulp).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from odokit.core._moments import CLOSED_TERMS, MOMENT_NAMES, NUMERATORS, SERIES, n_terms
from odokit.core._special import SINC_COEFFICIENTS
from odokit.core.checks import FloatArray

__all__ = ["covariance_history", "dead_reckon_compiled"]

_KIND = {"1": 0, "sin": 1, "cos": 2, "vers": 3}
_TABLE = np.ascontiguousarray(np.array([SERIES[n][1] for n in MOMENT_NAMES]).T)
_PARITY = np.array([SERIES[n][0] for n in MOMENT_NAMES], dtype=np.int64)
_MEXP = np.array([NUMERATORS[n][0] for n in MOMENT_NAMES], dtype=np.int64)
_CTERMS = np.array(
    [
        (j, coef, p, _KIND[kind], k)
        for j, n in enumerate(MOMENT_NAMES)
        for coef, p, kind, k in CLOSED_TERMS[n]
    ],
    dtype=np.float64,
)
_I = {n: i for i, n in enumerate(MOMENT_NAMES)}


@njit(cache=True)
def _closed(a, cterms, mexp, out):  # type: ignore[no-untyped-def]
    """The 14 moments for |a| >= 1 from the closed-form table (rare in real logs)."""
    s1, c1 = np.sin(a), np.cos(a)
    s2, c2 = np.sin(2.0 * a), np.cos(2.0 * a)
    h = np.sin(0.5 * a)
    v1 = 2.0 * h * h
    v2 = 2.0 * s1 * s1
    out[:] = 0.0
    for t in range(cterms.shape[0]):
        j = int(cterms[t, 0])
        kind = int(cterms[t, 3])
        k = int(cterms[t, 4])
        if kind == 0:
            f = 1.0
        elif kind == 1:
            f = s1 if k == 1 else s2
        elif kind == 2:
            f = c1 if k == 1 else c2
        else:
            f = v1 if k == 1 else v2
        out[j] += cterms[t, 1] * a ** int(cterms[t, 2]) * f
    for j in range(out.shape[0]):
        out[j] /= a ** mexp[j]
    out[10] = 0.5 * (v1 / a) ** 2  # sY: squared form, as in _moments._closed_form


@njit(cache=True)
def _max_small_angle(dl, dr, b):  # type: ignore[no-untyped-def]
    """Largest |dtheta| below 1 rad (the series branch), -1 if there is none."""
    out = -1.0
    for i in range(dl.shape[0]):
        a = abs(dr[i] - dl[i]) / b
        if a < 1.0 and a > out:
            out = a
    return out


@njit(cache=True)
def _store(out, k, xx, xy, xt, yy, yt, tt):  # type: ignore[no-untyped-def]
    out[k, 0, 0] = xx
    out[k, 0, 1] = out[k, 1, 0] = xy
    out[k, 0, 2] = out[k, 2, 0] = xt
    out[k, 1, 1] = yy
    out[k, 1, 2] = out[k, 2, 1] = yt
    out[k, 2, 2] = tt


@njit(cache=True, inline="always")
def _arc_moments(a, nt, table, parity, cterms, mexp, m):  # type: ignore[no-untyped-def]
    """The 14 moments of an arc turning by ``a`` into ``m`` (as _moments.arc_moments)."""
    if abs(a) < 1.0:
        # Horner in a^2 for all 14 moments at once (table is (terms, 14)): the inner
        # loop is independent work, so the 14 dependent chains run side by side.
        a2 = a * a
        nm = table.shape[1]
        for j in range(nm):
            m[j] = table[nt - 1, j]
        for t in range(nt - 2, -1, -1):
            for j in range(nm):
                m[j] = m[j] * a2 + table[t, j]
        for j in range(nm):
            if parity[j]:
                m[j] *= a
    else:
        _closed(a, cterms, mexp, m)


@njit(cache=True, inline="always")
def _step(xx, xy, xt, yy, yt, tt, m, ds, q_ss, q_st, q_tt, c, s, dx, dy):  # type: ignore[no-untyped-def]
    """One sample: the arc's input covariance (Kelly eq. 11, start frame), rotated by the
    start heading (``c, s``), added after carrying P by T(dx, dy) (Kelly eq. 9)."""
    qd = q_st * ds
    qdd = q_tt * ds * ds
    # order of MOMENT_NAMES: cc ss cs c s X Y cX cY sX sY XX YY XY
    bxx = q_ss * m[0] - 2.0 * qd * m[8] + qdd * m[12]
    bxy = q_ss * m[2] + qd * (m[7] - m[10]) - qdd * m[13]
    bxt = q_st * m[3] - q_tt * ds * m[6]
    byy = q_ss * m[1] + 2.0 * qd * m[9] + qdd * m[11]
    byt = q_st * m[4] + q_tt * ds * m[5]
    cc, ss, cs = c * c, s * s, c * s
    xt2 = xt - dy * tt
    yt2 = yt + dx * tt
    return (
        xx - dy * (xt + xt2) + cc * bxx - 2.0 * cs * bxy + ss * byy,
        xy - dy * yt + dx * xt2 + cs * (bxx - byy) + (cc - ss) * bxy,
        xt2 + c * bxt - s * byt,
        yy + dx * (yt + yt2) + ss * bxx + 2.0 * cs * bxy + cc * byy,
        yt2 + s * bxt + c * byt,
        tt + q_tt,
    )


@njit(cache=True)
def _history_given(ds, dth, q_ss, q_st, q_tt, poses, p0, nt, table, parity, cterms, mexp, out):  # type: ignore[no-untyped-def]
    """As :func:`_history` for any input densities along a trajectory of given poses."""
    m = np.empty(table.shape[1])
    xx, xy, xt, yy, yt, tt = p0[0], p0[1], p0[2], p0[3], p0[4], p0[5]
    _store(out, 0, xx, xy, xt, yy, yt, tt)
    for i in range(ds.shape[0]):
        _arc_moments(dth[i], nt, table, parity, cterms, mexp, m)
        xx, xy, xt, yy, yt, tt = _step(
            xx,
            xy,
            xt,
            yy,
            yt,
            tt,
            m,
            ds[i],
            q_ss[i],
            q_st[i],
            q_tt[i],
            np.cos(poses[i, 2]),
            np.sin(poses[i, 2]),
            poses[i + 1, 0] - poses[i, 0],
            poses[i + 1, 1] - poses[i, 1],
        )
        _store(out, i + 1, xx, xy, xt, yy, yt, tt)


@njit(cache=True)
def _history(dl, dr, b, kl, kr, poses, p0, nt, table, parity, cterms, mexp, sinc_c, out):  # type: ignore[no-untyped-def]
    nm = table.shape[1]
    m = np.empty(nm)
    xx, xy, xt, yy, yt, tt = p0[0], p0[1], p0[2], p0[3], p0[4], p0[5]
    _store(out, 0, xx, xy, xt, yy, yt, tt)
    px, py, pt = poses[0, 0], poses[0, 1], poses[0, 2]
    for i in range(dl.shape[0]):
        ds = 0.5 * (dl[i] + dr[i])
        a = (dr[i] - dl[i]) / b
        # the exact arc (odokit.core.kinematics): chord ds sinc(a/2) towards theta + a/2
        h = 0.5 * a
        if abs(h) < 1.0:
            h2 = h * h
            sh = sinc_c[sinc_c.shape[0] - 1]
            for t in range(sinc_c.shape[0] - 2, -1, -1):
                sh = sh * h2 + sinc_c[t]
        else:
            sh = np.sin(h) / h
        chord = ds * sh
        phi = pt + h
        dx = chord * np.cos(phi)
        dy = chord * np.sin(phi)
        c = np.cos(pt)
        s = np.sin(pt)
        px += dx
        py += dy
        pt += a
        poses[i + 1, 0] = px
        poses[i + 1, 1] = py
        poses[i + 1, 2] = pt
        # This loop repeats _arc_moments and _step by hand: calling them here (even with
        # inline="always") measured 135 ms against 96 ms for 10^6 samples.
        if abs(a) < 1.0:
            # Horner in a^2 for all 14 moments at once (table is (terms, 14)): the inner
            # loop is independent work, so the 14 dependent chains run side by side.
            a2 = a * a
            for j in range(nm):
                m[j] = table[nt - 1, j]
            for t in range(nt - 2, -1, -1):
                for j in range(nm):
                    m[j] = m[j] * a2 + table[t, j]
            for j in range(nm):
                if parity[j]:
                    m[j] *= a
        else:
            _closed(a, cterms, mexp, m)
        ql = kl * kl * abs(dl[i])
        qr = kr * kr * abs(dr[i])
        q_ss = 0.25 * (ql + qr)
        q_st = (qr - ql) / (2.0 * b)
        q_tt = (ql + qr) / (b * b)
        qd = q_st * ds
        qdd = q_tt * ds * ds
        # order of MOMENT_NAMES: cc ss cs c s X Y cX cY sX sY XX YY XY
        bxx = q_ss * m[0] - 2.0 * qd * m[8] + qdd * m[12]
        bxy = q_ss * m[2] + qd * (m[7] - m[10]) - qdd * m[13]
        bxt = q_st * m[3] - q_tt * ds * m[6]
        byy = q_ss * m[1] + 2.0 * qd * m[9] + qdd * m[11]
        byt = q_st * m[4] + q_tt * ds * m[5]
        cc, ss, cs = c * c, s * s, c * s
        uxx = cc * bxx - 2.0 * cs * bxy + ss * byy
        uxy = cs * (bxx - byy) + (cc - ss) * bxy
        uxt = c * bxt - s * byt
        uyy = ss * bxx + 2.0 * cs * bxy + cc * byy
        uyt = s * bxt + c * byt
        # P <- T P T^T + U, T = [[1, 0, -dy], [0, 1, dx], [0, 0, 1]] (Kelly eq. 9)
        xt2 = xt - dy * tt
        yt2 = yt + dx * tt
        xx = xx - dy * (xt + xt2) + uxx
        xy = xy - dy * yt + dx * xt2 + uxy
        yy = yy + dx * (yt + yt2) + uyy
        xt = xt2 + uxt
        yt = yt2 + uyt
        tt = tt + q_tt
        _store(out, i + 1, xx, xy, xt, yy, yt, tt)


def dead_reckon_compiled(
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    kl: float,
    kr: float,
    pose0: FloatArray,
    p0: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Poses (N + 1, 3) and covariances (N + 1, 3, 3) for validated inputs
    (``p0`` the initial covariance as six components)."""
    a_max = _max_small_angle(dl, dr, b)
    nt = n_terms(a_max) if a_max >= 0.0 else 1
    n = dl.shape[0]
    poses = np.empty((n + 1, 3))
    poses[0] = pose0
    covs = np.empty((n + 1, 3, 3))
    _history(
        dl, dr, b, kl, kr, poses, p0, nt, _TABLE, _PARITY, _CTERMS, _MEXP, SINC_COEFFICIENTS, covs
    )
    return poses, covs


assert [_I[n] for n in ("cc", "ss", "cs", "c", "s", "X", "Y", "cX", "cY", "sX", "sY")] == list(
    range(11)
) and [_I[n] for n in ("XX", "YY", "XY")] == [11, 12, 13]


def covariance_history(
    ds: FloatArray,
    dth: FloatArray,
    q: tuple[FloatArray, FloatArray, FloatArray],
    poses: FloatArray,
    p0: FloatArray,
) -> FloatArray:
    """Covariances (N + 1, 3, 3) along a trajectory of given poses for per-sample input
    densities ``q = (q_ss, q_st, q_tt)``; ``p0`` the initial covariance's six components."""
    small = np.abs(dth)
    small = small[small < 1.0]
    nt = n_terms(float(small.max())) if small.size else 1
    covs = np.empty((ds.shape[0] + 1, 3, 3))
    q_ss, q_st, q_tt = (np.ascontiguousarray(v, dtype=np.float64) for v in q)
    _history_given(ds, dth, q_ss, q_st, q_tt, poses, p0, nt, _TABLE, _PARITY, _CTERMS, _MEXP, covs)
    return covs

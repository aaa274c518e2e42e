"""One sample of dead reckoning and its covariance in plain Python floats.

The same maths as the vectorized path (:func:`odokit.core.kinematics.arc_step`,
:func:`odokit.core.chong_kleeman.motion_covariance_body`, :mod:`odokit.core._sym`) for a
single arc, without numpy: on one sample numpy's per-call overhead (about 1 us per
operation on a 1-element array) is the whole cost, so the online estimator's update runs
here. The arc moments come from the same series tables (:mod:`odokit.core._moments`),
truncated by the same rule; turns of 1 rad or more in one sample (rare) take the
vectorized closed forms. Results agree with the vectorized path to rounding (tested to
1e-12 in ``tests/core/test_fast_paths.py``).

Covariances are six-component tuples ``(xx, xy, xt, yy, yt, tt)`` of the world-frame
pose covariance (as :mod:`odokit.core._sym`); ``theta`` accumulated, rad.
"""

from __future__ import annotations

import math

import numpy as np

from odokit.core._moments import MOMENT_NAMES, SERIES, arc_moments, n_terms
from odokit.core._special import SINC_COEFFICIENTS
from odokit.core.checks import FloatArray, finite_result, named, overflow_guard

__all__ = [
    "arc_moments_float",
    "arc_step_float",
    "clearly_pd",
    "correct_float",
    "correct_pose",
    "correct_reference",
    "matrix",
    "six_of",
    "valid_fix_floats",
    "wheel_step",
]

Six = tuple[float, float, float, float, float, float]
Pose = tuple[float, float, float]

# (14, nt) coefficient tables in powers of a^2, one per series length (a small matrix
# product is the cheapest way to evaluate 14 short polynomials from Python)
_TABLES = [
    np.ascontiguousarray(np.array([SERIES[n][1][:nt] for n in MOMENT_NAMES]))
    for nt in range(SERIES["cc"][1].size + 1)
]
_ODD = tuple(i for i, n in enumerate(MOMENT_NAMES) if SERIES[n][0])  # times a
_SINC = tuple(float(c) for c in SINC_COEFFICIENTS[::-1])  # highest power first


def arc_moments_float(a: float) -> list[float]:
    """The 14 arc moments (order of :data:`MOMENT_NAMES`) for one turning angle ``a``."""
    if not abs(a) < 1.0:
        m = arc_moments(np.array(a))
        return [float(m[n]) for n in MOMENT_NAMES]
    nt = n_terms(abs(a))
    a2 = a * a
    powers = [1.0] * nt
    for j in range(1, nt):
        powers[j] = powers[j - 1] * a2
    out: list[float] = (_TABLES[nt] @ np.array(powers)).tolist()
    for i in _ODD:
        out[i] *= a
    return out


def arc_step_float(
    x: float, y: float, theta: float, dl: float, dr: float, b: float
) -> tuple[float, float, float]:
    """The pose after one exact arc (as :func:`odokit.core.kinematics.arc_step`)."""
    ds = 0.5 * (dl + dr)
    dth = (dr - dl) / b
    h = 0.5 * dth
    if abs(h) < 1.0:
        h2 = h * h
        sh = 0.0
        for c in _SINC:
            sh = sh * h2 + c
    else:
        sh = math.sin(h) / h
    chord = ds * sh
    phi = theta + h
    return x + chord * math.cos(phi), y + chord * math.sin(phi), theta + dth


def wheel_step(
    p: Six,
    theta0: float,
    dx: float,
    dy: float,
    dl: float,
    dr: float,
    b: float,
    kl: float,
    kr: float,
    slip: tuple[float, float, float] | None = None,
) -> Six:
    """``T(d) P T(d)^T + U`` for one wheel-noise arc (Chong & Kleeman eq. 23, Kelly eq. 9).

    ``theta0`` the arc's start heading, ``(dx, dy)`` its displacement; ``U`` is eq. 25 as
    Kelly's eq. 11 in the start frame (:func:`odokit.core.chong_kleeman.input_covariance_body`)
    rotated by ``theta0``. ``slip``: the squared constants ``(along**2, turn_along**2,
    turn_heading**2)`` of a :class:`~odokit.core.error_model.SlipNoise`, whose input
    variances over the arc are added to the wheel noise's; None for none.
    """
    ds = 0.5 * (dl + dr)
    dth = (dr - dl) / b
    m = arc_moments_float(dth)
    ql = kl * kl * abs(dl)  # eq. 4
    qr = kr * kr * abs(dr)
    q_ss = 0.25 * (ql + qr)
    q_st = (qr - ql) / (2.0 * b)
    q_tt = (ql + qr) / (b * b)
    if slip is not None:  # SlipNoise: along^2 |ds| + turn_along^2 |dth|, turn_heading^2 |dth|
        q_ss += slip[0] * abs(ds) + slip[1] * abs(dth)
        q_tt += slip[2] * abs(dth)
    qd = q_st * ds
    qdd = q_tt * ds * ds
    # order of MOMENT_NAMES: cc ss cs c s X Y cX cY sX sY XX YY XY (Kelly eq. 11)
    bxx = q_ss * m[0] - 2.0 * qd * m[8] + qdd * m[12]
    bxy = q_ss * m[2] + qd * (m[7] - m[10]) - qdd * m[13]
    bxt = q_st * m[3] - q_tt * ds * m[6]
    byy = q_ss * m[1] + 2.0 * qd * m[9] + qdd * m[11]
    byt = q_st * m[4] + q_tt * ds * m[5]
    c, s = math.cos(theta0), math.sin(theta0)
    cc, ss, cs = c * c, s * s, c * s
    xx, xy, xt, yy, yt, tt = p
    xt2 = xt - dy * tt  # T(d) P T(d)^T, T = [[1, 0, -dy], [0, 1, dx], [0, 0, 1]]
    yt2 = yt + dx * tt
    return (
        xx - dy * (xt + xt2) + (cc * bxx - 2.0 * cs * bxy + ss * byy),
        xy - dy * yt + dx * xt2 + (cs * (bxx - byy) + (cc - ss) * bxy),
        xt2 + (c * bxt - s * byt),
        yy + dx * (yt + yt2) + (ss * bxx + 2.0 * cs * bxy + cc * byy),
        yt2 + (s * bxt + c * byt),
        tt + q_tt,
    )


_ORDER = ("cc", "ss", "cs", "c", "s", "X", "Y", "cX", "cY", "sX", "sY", "XX", "YY", "XY")
assert MOMENT_NAMES == _ORDER, "wheel_step indexes the moments in this order"


# ----------------------------------------------------------------- EKF correction
# A covariance counts as clearly positive definite when its determinant exceeds this
# share of trace^3 (trace^2 for 2 x 2): its smallest eigenvalue is then at least about
# 4e-13 of the trace, far above the rounding of the determinant and of ``eigh``, so the
# float test and the eigenvalue test of the reference cannot disagree.
_PD_MARGIN = 1e-13


def clearly_pd(m: list[list[float]]) -> bool:
    """Whether a symmetric 2 x 2 or 3 x 3 matrix is positive definite by a wide margin."""
    if len(m) == 2:
        (a, b), (_, d) = m
        tr = a + d
        return a > 0.0 and a * d - b * b > _PD_MARGIN * tr * tr
    (a, b, c), (_, d, e), (_, _, f) = m
    tr = a + d + f
    det = a * (d * f - e * e) - b * (b * f - e * c) + c * (b * e - d * c)
    return a > 0.0 and a * d - b * b > 0.0 and det > _PD_MARGIN * tr * tr * tr


Nine = tuple[float, float, float, float, float, float, float, float, float]


def _inverse(s: Nine, m: int) -> Nine:
    """The inverse of a 3 x 3 matrix (row-major), or of its leading 2 x 2 block padded
    with zeros (``m == 2``)."""
    a, b, c, d, e, f, g, h, i = s
    if m == 2:
        det = a * e - b * d
        return (e / det, -b / det, 0.0, -d / det, a / det, 0.0, 0.0, 0.0, 0.0)
    c0, c1, c2 = e * i - f * h, c * h - b * i, b * f - c * e
    det = a * c0 + d * c1 + g * c2
    return (
        c0 / det, c1 / det, c2 / det,
        (f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det,
        (d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det,
    )  # fmt: skip


def _mm(u: Nine, v: Nine) -> Nine:
    """``u @ v``, 3 x 3 row-major."""
    a, b, c, d, e, f, g, h, i = u
    p, q, r, s, t, w, x, y, z = v
    return (
        a * p + b * s + c * x, a * q + b * t + c * y, a * r + b * w + c * z,
        d * p + e * s + f * x, d * q + e * t + f * y, d * r + e * w + f * z,
        g * p + h * s + i * x, g * q + h * t + i * y, g * r + h * w + i * z,
    )  # fmt: skip


def _mmt(u: Nine, v: Nine) -> Six:
    """The six upper components of ``u @ v.T`` (:mod:`odokit.core._sym`'s order)."""
    a, b, c, d, e, f, g, h, i = u
    p, q, r, s, t, w, x, y, z = v
    return (
        a * p + b * q + c * r, a * s + b * t + c * w, a * x + b * y + c * z,
        d * s + e * t + f * w, d * x + e * y + f * z, g * x + h * y + i * z,
    )  # fmt: skip


def correct_float(
    pose: Pose, p: Six, z: list[float], r: list[list[float]]
) -> tuple[Pose, Six] | None:
    """One EKF correction with ``H = I`` (pose fix, ``len(z) == 3``) or ``[I 0]``
    (position fix, done as a pose fix whose third row and column of ``S^-1`` and ``R``
    are zeros: the same products, plus exact zeros), Joseph form, heading innovation
    wrapped (as ``odokit.core.ekf``).

    None when the result is not finite or not clearly positive definite
    (:func:`clearly_pd`): the caller then takes the reference path (its checks, its
    rounding clip)."""
    m = len(z)
    xx, xy, xt, yy, yt, tt = p
    pm = (xx, xy, xt, xy, yy, yt, xt, yt, tt)
    if m == 3:
        (r0, r1, r2), (r3, r4, r5), (r6, r7, r8) = r
        y2 = math.remainder(z[2] - pose[2], 2 * math.pi)
    else:
        (r0, r1), (r3, r4) = r
        r2 = r5 = r6 = r7 = r8 = y2 = 0.0
    rm = (r0, r1, r2, r3, r4, r5, r6, r7, r8)
    try:  # a determinant that underflows (variances <= 1e-160): the reference path
        si = _inverse(tuple(a + b for a, b in zip(pm, rm, strict=True)), m)  # type: ignore[arg-type]
    except ZeroDivisionError:
        return None
    k = _mm(pm, si)
    y0, y1 = z[0] - pose[0], z[1] - pose[1]
    x = (
        pose[0] + (k[0] * y0 + k[1] * y1 + k[2] * y2),
        pose[1] + (k[3] * y0 + k[4] * y1 + k[5] * y2),
        pose[2] + (k[6] * y0 + k[7] * y1 + k[8] * y2),
    )
    am = (1.0 - k[0], -k[1], -k[2], -k[3], 1.0 - k[4], -k[5], -k[6], -k[7], 1.0 - k[8])
    jo = _mmt(_mm(am, pm), am)
    kr = _mmt(_mm(k, rm), k)
    six = (jo[0] + kr[0], jo[1] + kr[1], jo[2] + kr[2], jo[3] + kr[3], jo[4] + kr[4], jo[5] + kr[5])
    s = [[six[0], six[1], six[2]], [six[1], six[3], six[4]], [six[2], six[4], six[5]]]
    if not (all(map(math.isfinite, x)) and all(map(math.isfinite, six)) and clearly_pd(s)):
        return None
    return x, six


def correct_reference(
    x: FloatArray, p: FloatArray, z: FloatArray, cov: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """The EKF correction in numpy 3 x 3 matrices (the reference of :func:`correct_float`).

    Written so that a prior far wider than the fix (the unknown start of
    :mod:`odokit.core.ekf`, variances 1e30 against 1e-4) and fixes at the float64 extremes
    (variances 1e-300 or 1e308) lose nothing to rounding: ``S^-1`` from ``S`` scaled to
    unit diagonal (Jacobi), and, for a prior wider than the fix, the measured block of
    ``I - K H`` as ``R S^-1`` (equal to ``I - P_MM S^-1`` since ``S = P_MM + R``), never
    as a difference of two numbers near 1 (whose rounding, eps^2 times the prior, would
    swamp the fix's variance); for a fix wider than the prior, ``K = P H^T S^-1`` as it
    is (a fix of variance 1e308 then gives a gain of 1e-300, not a rounding of 1e-16)."""
    m = z.size
    y = z - x[:m]
    if m == 3:
        y[2] = math.remainder(y[2], 2 * math.pi)
    s = p[:m, :m] + cov
    d = np.sqrt(np.diag(s))
    g = np.linalg.inv(s / d[:, None] / d[None, :]) / d[:, None] / d[None, :]  # S^-1
    g = 0.5 * (g + g.T)
    k = p[:, :m] @ g
    a = np.eye(3)
    a[:, :m] -= k
    if np.trace(p[:m, :m]) > np.trace(cov):  # a prior wider than the fix: K_MM near I
        a[:m, :m] = cov @ g
        k[:m] = np.eye(m) - a[:m, :m]
    p_new = a @ p @ a.T + k @ cov @ k.T  # Joseph form
    return x + k @ y, _clip_rounding(0.5 * (p_new + p_new.T))


def _clip_rounding(p: FloatArray) -> FloatArray:
    """The Joseph form is PSD in exact arithmetic; rounding leaves eigenvalues of a few ulp
    of the *prior's* norm below zero, which can be far more than ulps of the (much smaller)
    corrected covariance, e.g. a rank-one prior corrected by a precise fix. Those are set to
    zero (the nearest PSD matrix), so the filter never refuses a covariance it made. The
    eigenvalues are those of ``p`` scaled by a power of two to order one (exact), so that
    entries near the float64 limits neither overflow nor stall the eigensolver."""
    top = float(np.max(np.abs(p)))
    if not (math.isfinite(top) and top > 0.0):
        return p
    scale = math.ldexp(1.0, math.frexp(top)[1])
    lam, vec = np.linalg.eigh(p / scale)
    if lam[0] >= 0.0:
        return p
    out: FloatArray = (vec * np.clip(lam, 0.0, None)) @ vec.T * scale
    return 0.5 * (out + out.T)


def correct_pose(pose: Pose, p: Six, z: FloatArray, cov: FloatArray) -> tuple[Pose, Six]:
    """:func:`correct_float` where it applies, else :func:`correct_reference`, with the
    reference's checks: a result that is not finite raises ``OdokitInputError``.

    The float path only where the prior's measured variances are within 1e8 of the fix's
    (the rounding of ``I - K H`` there stays below 1e-24 of the fix's variance); a prior
    far wider (the unknown start) or a fix at the extremes takes the reference."""
    zl, cl = z.tolist(), cov.tolist()
    m = len(zl)
    prior = p[0] + p[3] + (p[5] if m == 3 else 0.0)
    fix = cl[0][0] + cl[1][1] + (cl[2][2] if m == 3 else 0.0)
    out = correct_float(pose, p, zl, cl) if prior <= 1e8 * fix else None
    if out is not None:
        return out
    with overflow_guard():
        x, c = correct_reference(np.array(pose), matrix(p), z, cov)
    names = named("fix z", "fix cov")
    xf = finite_result(x, "pose", names).tolist()
    return (xf[0], xf[1], xf[2]), six_of(finite_result(c, "covariance", names))


def matrix(c: Six) -> FloatArray:
    """The 3 x 3 matrix of six components."""
    xx, xy, xt, yy, yt, tt = c
    return np.array([[xx, xy, xt], [xy, yy, yt], [xt, yt, tt]])


def six_of(m: FloatArray) -> Six:
    """The six upper components of a symmetric 3 x 3 matrix, as floats."""
    c = m.tolist()
    return (c[0][0], c[0][1], c[0][2], c[1][1], c[1][2], c[2][2])


def valid_fix_floats(z: object, c: object) -> list[list[float]] | None:
    """The symmetrized covariance of a fix that clearly passes ``Fix``'s checks (float64
    arrays, shapes (m,) and (m, m), finite, symmetric to 1e-12, :func:`clearly_pd`), or
    None: the caller then runs the checks themselves."""
    if not (type(z) is np.ndarray and type(c) is np.ndarray and z.dtype == c.dtype == float):
        return None
    m = z.size
    if z.shape not in ((2,), (3,)) or c.shape != (m, m):
        return None
    zl, cl = z.tolist(), c.tolist()
    if not (all(map(math.isfinite, zl)) and all(math.isfinite(v) for r in cl for v in r)):
        return None
    pairs = ((0, 1),) if m == 2 else ((0, 1), (0, 2), (1, 2))
    for i, j in pairs:  # np.allclose(c, c.T, rtol=1e-12, atol=0), both ways
        a, b = cl[i][j], cl[j][i]
        if abs(a - b) > 1e-12 * min(abs(a), abs(b)):
            return None
        cl[i][j] = cl[j][i] = 0.5 * (a + b)
    return cl if clearly_pd(cl) else None

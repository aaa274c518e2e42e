"""One sample of dead reckoning and its covariance in plain Python floats.

The same maths as the vectorized path (:func:`odokit.core.kinematics.arc_step`,
:func:`odokit.core.chong_kleeman.motion_covariance_body`, :mod:`odokit.core._sym`) for a
single arc, without numpy: on one sample numpy's per-call overhead (about 1 us per
operation on a 1-element array) is the whole cost, so the online estimator's update runs
here. The arc moments come from the same series tables (:mod:`odokit.core._moments`),
truncated by the same rule; turns of 1 rad or more in one sample (rare) take the
vectorized closed forms. Results agree with the vectorized path to rounding (tested to
1e-12 in ``tests/test_fast_paths.py``).

Covariances are six-component tuples ``(xx, xy, xt, yy, yt, tt)`` of the world-frame
pose covariance (as :mod:`odokit.core._sym`); ``theta`` accumulated, rad.
"""

from __future__ import annotations

import math

import numpy as np

from odokit.core._moments import MOMENT_NAMES, SERIES, arc_moments, n_terms
from odokit.core._special import SINC_COEFFICIENTS

__all__ = ["arc_moments_float", "arc_step_float", "wheel_step"]

Six = tuple[float, float, float, float, float, float]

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
) -> Six:
    """``T(d) P T(d)^T + U`` for one wheel-noise arc (Chong & Kleeman eq. 23, Kelly eq. 9).

    ``theta0`` the arc's start heading, ``(dx, dy)`` its displacement; ``U`` is eq. 25 as
    Kelly's eq. 11 in the start frame (:func:`odokit.core.chong_kleeman.input_covariance_body`)
    rotated by ``theta0``.
    """
    ds = 0.5 * (dl + dr)
    m = arc_moments_float((dr - dl) / b)
    ql = kl * kl * abs(dl)  # eq. 4
    qr = kr * kr * abs(dr)
    q_ss = 0.25 * (ql + qr)
    q_st = (qr - ql) / (2.0 * b)
    q_tt = (ql + qr) / (b * b)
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

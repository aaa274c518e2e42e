"""First-order covariance of the wheel-noise model (Chong & Kleeman 1997).

Model
-----
Each wheel's distance error is white with variance ``k**2 |d|`` (eq. 4). Over an arc of
constant curvature with wheel distances ``L`` (left) and ``R`` (right), the errors are
spread uniformly along the arc. Linearized about the exact arc, the end-pose covariance is
``Cov(S_k) = Phi Cov(S_0) Phi^T + Cov(U_k)`` (eq. 23), with the transition matrix
``Phi = [[1, 0, -(y_k - y_0)], [0, 1, x_k - x_0], [0, 0, 1]]`` (eq. 21, Kelly's
Phi(t, tau)) and the motion part ``Cov(U_k)`` (eq. 25).

Numerics
--------
``Cov(U_k)`` is computed as Kelly's convolution integral (Kelly eq. 11) with the input
density of the wheel errors: distance ``ds = (e_L + e_R) / 2`` and heading
``dtheta = (e_R - e_L) / B``. In the arc's start frame it is a combination of 14 moments of
the arc, each an entire function of the turning angle evaluated without cancellation
(:mod:`odokit.core._moments`); the result is then rotated into the world frame. This
equals the printed eq. 25, which is useless near ``L = R`` (it divides by ``(L - R)**3``),
and it reduces to eqs. 26-27 on straight lines and eq. 28 on turns on the spot.

Frames and angles
-----------------
All covariances here are of the world-frame pose ``[x, y, theta]``; ``theta`` is
accumulated, in radians. See :mod:`odokit.core.robot` for the sign conventions.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from odokit.core import _sym
from odokit.core._moments import arc_moments
from odokit.core.checks import (
    FloatArray,
    as_cov,
    as_finite,
    as_nonnegative_scalar,
    as_pose,
    as_positive_scalar,
    finite_result,
    named,
    overflow_guard,
)
from odokit.core.kinematics import arc_step
from odokit.errors import OdokitInputError

# the inputs a wheel-noise covariance is computed from, for overflow messages
WHEEL_NAMES = ("d_left", "d_right", "wheel_base", "k_left", "k_right")
WHEEL_INPUTS = named(*WHEEL_NAMES)
COV_GROWTH = " (variances grow as k^2 |d|^3 / wheel_base^2)"

__all__ = [
    "COV_GROWTH",
    "WHEEL_INPUTS",
    "WHEEL_NAMES",
    "PoseCov",
    "arc_covariance",
    "eq25_printed",
    "propagate_arc",
    "spot_turn_covariance",
    "straight_line_covariance",
    "wheel_variances",
]


def wheel_variances(
    d_left: ArrayLike, d_right: ArrayLike, k_left: float, k_right: float
) -> tuple[FloatArray, FloatArray]:
    """Variances ``k**2 |d|`` of the two wheels' distance errors over moves ``d`` (eq. 4)."""
    return k_left * k_left * np.abs(d_left), k_right * k_right * np.abs(d_right)  # eq. 4


def wheel_densities(
    dl: FloatArray, dr: FloatArray, kl: float, kr: float, b: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Integrated densities of the (distance, heading) input errors of arcs (eq. 4).

    With ``e_L``, ``e_R`` of variances ``k**2 |d|``, ``ds = (e_L + e_R) / 2`` and
    ``dtheta = (e_R - e_L) / B``: returns ``(q_ss, q_st, q_tt)`` over each whole arc.
    """
    q_left, q_right = wheel_variances(dl, dr, kl, kr)
    return (
        0.25 * (q_left + q_right),
        (q_right - q_left) / (2.0 * b),
        (q_left + q_right) / (b * b),
    )


def input_covariance_body(
    ds: FloatArray, dth: FloatArray, q_ss: FloatArray, q_st: FloatArray, q_tt: FloatArray
) -> _sym.Sym:
    """Kelly eq. 11 over arcs, in their start frames, as six components (no validation).

    ``ds`` arc length, ``dth`` turning angle; ``q_ss``, ``q_st``, ``q_tt`` the variance and
    covariance of the distance and heading input errors accumulated over each arc, spread
    uniformly along it (any error model with a constant density along the arc).
    """
    m = arc_moments(dth)
    qd = q_st * ds
    qdd = q_tt * ds * ds
    # Kelly eq. 11 with G = [c, s, 0] (distance) and Phi G = [-dY, dX, 1] (heading).
    return (
        q_ss * m["cc"] - 2.0 * qd * m["cY"] + qdd * m["YY"],
        q_ss * m["cs"] + qd * (m["cX"] - m["sY"]) - qdd * m["XY"],
        q_st * m["c"] - q_tt * ds * m["Y"],
        q_ss * m["ss"] + 2.0 * qd * m["sX"] + qdd * m["XX"],
        q_st * m["s"] + q_tt * ds * m["X"],
        q_tt,
    )


def motion_covariance_body(
    ds: FloatArray,
    dth: FloatArray,
    dl: FloatArray,
    dr: FloatArray,
    kl: float,
    kr: float,
    b: float,
) -> _sym.Sym:
    """``Cov(U)`` of wheel-noise arcs in their start frames (eq. 25), six components."""
    return input_covariance_body(ds, dth, *wheel_densities(dl, dr, kl, kr, b))


def _wheel_arrays(
    d_left: ArrayLike, d_right: ArrayLike, heading0: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    dl = as_finite(d_left, "d_left")
    dr = as_finite(d_right, "d_right")
    h0 = as_finite(heading0, "heading0")
    try:
        dl, dr, h0 = np.broadcast_arrays(dl, dr, h0)
    except ValueError as exc:
        raise OdokitInputError(
            "Expected `d_left`, `d_right` and `heading0` to broadcast together, got shapes "
            f"{np.shape(d_left)}, {np.shape(d_right)} and {np.shape(heading0)}"
        ) from exc
    return dl, dr, h0


def arc_covariance(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float,
    k_left: float = 0.0,
    k_right: float = 0.0,
    heading0: ArrayLike = 0.0,
) -> FloatArray:
    """Motion covariance ``Cov(U_k)`` of constant-curvature arcs (Chong & Kleeman eq. 25).

    Parameters
    ----------
    d_left, d_right : array_like, shape (...)
        Wheel distances of each arc, m (negative backward).
    wheel_base : float
        m.
    k_left, k_right : float
        Wheel-noise constants, m^(1/2) (eq. 4).
    heading0 : array_like, shape (...)
        Heading at the start of each arc, rad.

    Returns
    -------
    ndarray, shape (..., 3, 3)
        World-frame covariance of the end pose caused by the arc's own wheel noise, for a
        start pose known exactly. Accurate to about 1e-15 relative at every curvature,
        including ``d_left == d_right`` (eq. 27) and ``d_left == -d_right`` (eq. 28).

    References
    ----------
    Chong & Kleeman 1997, eqs. 25-28; Kelly 2002, eq. 11.

    Examples
    --------
    The straight line of eq. 27 (1 m, B = 0.4 m, k = 0.01 m^1/2 on both wheels):

    >>> c = arc_covariance(1.0, 1.0, 0.4, 0.01, 0.01)
    >>> np.allclose(c, [[5e-5, 0, 0], [0, 4.1666666667e-4, 6.25e-4], [0, 6.25e-4, 1.25e-3]])
    True
    """
    dl, dr, h0 = _wheel_arrays(d_left, d_right, heading0)
    b = as_positive_scalar(wheel_base, "wheel_base")
    kl = np.float64(as_nonnegative_scalar(k_left, "k_left"))  # numpy: overflow gives inf,
    kr = np.float64(as_nonnegative_scalar(k_right, "k_right"))  # which is checked below
    with overflow_guard():
        ds = 0.5 * (dl + dr)
        dth = (dr - dl) / b
        body = motion_covariance_body(ds, dth, dl, dr, kl, kr, b)
        out = _sym.to_matrix(_sym.rotate(body, np.cos(h0), np.sin(h0)))
    return finite_result(out, "covariance", WHEEL_INPUTS, COV_GROWTH)


class PoseCov(NamedTuple):
    """A pose and its covariance (unpacks as ``pose, cov``)."""

    pose: FloatArray
    cov: FloatArray


def propagate_arc(
    pose: ArrayLike,
    cov: ArrayLike | None,
    d_left: float,
    d_right: float,
    wheel_base: float,
    k_left: float = 0.0,
    k_right: float = 0.0,
) -> PoseCov:
    """Mean and covariance after one arc: ``Phi P Phi^T + Cov(U_k)`` (eqs. 21, 23, 25).

    One step of the recursion that :func:`odokit.dead_reckon` runs over a whole log (and
    :func:`odokit.core.kelly.propagate` over any error model).

    Parameters
    ----------
    pose : array_like, shape (3,)
    cov : array_like, shape (3, 3), or None for an exactly known start
    d_left, d_right, wheel_base, k_left, k_right
        As in :func:`arc_covariance`.

    Returns
    -------
    PoseCov
        ``.pose`` shape (3,), ``.cov`` shape (3, 3).
    """
    p0 = as_pose(pose, "pose")
    p = as_cov(cov, "cov")
    p1 = arc_step(p0, d_left, d_right, wheel_base)
    u = arc_covariance(d_left, d_right, wheel_base, k_left, k_right, heading0=p0[2])
    with overflow_guard():
        moved = _sym.transition(_sym.from_matrix(p), p1[0] - p0[0], p1[1] - p0[1])
        out = _sym.to_matrix(moved) + u  # eqs. 21, 23
    return PoseCov(p1, finite_result(out, "covariance", named(*WHEEL_NAMES, "cov"), COV_GROWTH))


def straight_line_covariance(
    distance: ArrayLike,
    wheel_base: float,
    k_left: float = 0.0,
    k_right: float = 0.0,
    heading0: ArrayLike = 0.0,
) -> FloatArray:
    """``Cov(U_k)`` of a straight line of signed length ``distance`` (eqs. 26-27).

    Eq. 27 (heading 0) in closed form, rotated to ``heading0``. This is eq. 26 with its
    (2, 2) entry corrected: the printed ``D**2 / (3 B**2) sin^2(theta)`` term must read
    ``cos^2(theta)`` (the rotation of eq. 27 by ``theta``; checked in the tests).

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    d = as_finite(distance, "distance")
    h = as_finite(heading0, "heading0")
    d, h = np.broadcast_arrays(d, h)
    b = as_positive_scalar(wheel_base, "wheel_base")
    kl = np.float64(as_nonnegative_scalar(k_left, "k_left"))  # numpy: overflow gives inf,
    kr = np.float64(as_nonnegative_scalar(k_right, "k_right"))  # which is checked below
    with overflow_guard():  # checked below: one clear error, never inf or NaN
        ksum = kr**2 + kl**2
        kdif = kr**2 - kl**2
        ad = np.abs(d)
        body = (  # Chong & Kleeman eq. 27, |D| for backward motion
            0.25 * ad * ksum,
            ad * d * kdif / (4.0 * b),
            ad * kdif / (2.0 * b),
            ad * d * d * ksum / (3.0 * b * b),
            ad * d * ksum / (2.0 * b * b),
            ad * ksum / (b * b),
        )
        cov = _sym.to_matrix(_sym.rotate(body, np.cos(h), np.sin(h)))
    return finite_result(
        cov, "covariance", named("distance", "wheel_base", "k_left", "k_right"), COV_GROWTH
    )


def spot_turn_covariance(
    dtheta: ArrayLike,
    wheel_base: float,
    k_left: float = 0.0,
    k_right: float = 0.0,
    heading0: ArrayLike = 0.0,
) -> FloatArray:
    """``Cov(U_k)`` of a turn on the spot by ``dtheta`` radians (eq. 28).

    Evaluated as the arc with ``L = -B dtheta / 2``, ``R = B dtheta / 2``: the printed
    eq. 28 agrees with it (checked in the tests) but cancels for small ``dtheta``
    (``sin 2 theta_k - sin 2 theta_0``), this does not.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    dt = as_finite(dtheta, "dtheta")
    b = as_positive_scalar(wheel_base, "wheel_base")
    half = 0.5 * b * dt
    return arc_covariance(-half, half, b, k_left, k_right, heading0)


def eq25_printed(
    d_left: float,
    d_right: float,
    wheel_base: float,
    k_left: float,
    k_right: float,
    heading0: float = 0.0,
) -> FloatArray:
    """Eq. 25 exactly as printed, for reference only: it cancels catastrophically near L = R.

    ``r = B (L + R) / (2 (L - R))`` (the negative of the signed radius of curvature) and
    ``theta_k = theta_0 + (R - L) / B``. Undefined for ``L == R``. Use
    :func:`arc_covariance` instead; this exists so the tests and docs can show where the
    printed form fails.
    """
    L, R, B = float(d_left), float(d_right), float(wheel_base)
    if L == R:
        raise OdokitInputError("eq25_printed: undefined for d_left == d_right (straight line)")
    kl, kr, t0 = float(k_left), float(k_right), float(heading0)
    sin, cos = np.sin, np.cos
    r = B * (L + R) / (2 * (L - R))
    tk = t0 + (R - L) / B
    a1 = kr**2 * abs(R) * L + kl**2 * R * abs(L)
    a2 = kr**2 * abs(R) + kl**2 * abs(L)
    a3 = kr**2 * L**2 * abs(R) + kl**2 * R**2 * abs(L)
    d2 = (L - R) ** 2
    d3 = 4 * (L - R) ** 3
    c11 = (
        -2 * r / d2 * a1 * (sin(t0) - sin(tk)) * cos(tk)
        + (r / B * cos(tk)) ** 2 * a2
        - B / d3 * (2 * (tk - t0) - sin(2 * t0) + sin(2 * tk)) * a3
    )
    c22 = (
        -2 * r / d2 * a1 * (cos(tk) - cos(t0)) * sin(tk)
        + (r / B * sin(tk)) ** 2 * a2
        - B / d3 * (2 * (tk - t0) + sin(2 * t0) - sin(2 * tk)) * a3
    )
    c33 = a2 / B**2
    c12 = (
        -r / d2 * a1 * (cos(2 * tk) - cos(t0 + tk))
        + 0.5 * (r / B) ** 2 * sin(2 * tk) * a2
        - B / d3 * (cos(2 * t0) - cos(2 * tk)) * a3
    )
    c13 = a1 / d2 * (sin(t0) - sin(tk)) - r / B**2 * cos(tk) * a2
    c23 = a1 / d2 * (cos(tk) - cos(t0)) - r / B**2 * sin(tk) * a2
    return np.array([[c11, c12, c13], [c12, c22, c23], [c13, c23, c33]])  # eq. 25

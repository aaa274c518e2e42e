"""Exact dead reckoning of a differential-drive robot.

Each sample's wheel increments ``(d_left, d_right)`` are one arc of constant curvature
(both wheels turning at constant rates during the sample). With
``ds = (d_left + d_right) / 2`` and ``dtheta = (d_right - d_left) / wheel_base``, the arc
moves the axle centre along the chord of length ``ds * sinc(dtheta / 2)`` in the direction
``heading0 + dtheta / 2`` (``sinc(h) = sin(h) / h``). This form is exact, has no division by
the curvature, and is well-behaved on straight lines, turns on the spot, zero motion and
backward motion alike. Poses follow the conventions of :mod:`odokit.core.robot`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from odokit.core._special import dsinc, sinc
from odokit.core.checks import (
    FloatArray,
    as_finite,
    as_pose,
    as_positive_scalar,
    finite_result,
    named,
    overflow_guard,
)
from odokit.errors import OdokitInputError

__all__ = [
    "MAX_HEADING",
    "arc_input_jacobians",
    "arc_jacobians",
    "arc_step",
    "arc_wheel_jacobians",
    "check_headings",
    "integrate",
    "integrate_unchecked",
    "transport",
    "wheel_increments",
]

MAX_HEADING = 2.0**32
"""Largest heading, and heading change, odokit accepts: ``2**32`` rad (4.3e9 rad, 6.8e8
turns; 136 years of turning at 1 rad/s).

float64 rounds a heading of magnitude below ``2**k`` by at most ``2**(k - 53)``: below
this bound by at most ``2**-21`` rad (4.8e-7 rad, 0.1 arcsec), finer than any odometry
resolves. Beyond it the rounding grows until it exceeds pi at ``2**54`` rad, and the sines
and cosines of the heading, hence the poses and covariances, are finite but meaningless;
such a heading (``--move 1e200,-1e200``, a tiny wheel base) is refused instead.
"""


def check_headings(dtheta: FloatArray, theta: FloatArray, names: str) -> None:
    """Refuse heading changes ``dtheta`` or accumulated headings ``theta`` (rad) beyond
    :data:`MAX_HEADING` in magnitude (or not finite); ``names`` the inputs they came from."""
    for what, v in (("heading change", dtheta), ("heading", theta)):
        with overflow_guard():
            bad = np.flatnonzero(~(np.abs(v) <= MAX_HEADING))
        if bad.size:
            raise OdokitInputError(
                f"Expected {names} to give every {what} within +-2**32 rad "
                f"({MAX_HEADING:.4g}), got {v[bad[0]]:.6g} rad at sample {int(bad[0])}: "
                "beyond it float64 rounds a heading by more than 5e-7 rad, and by more than "
                "pi beyond 2**54, so its sine and cosine carry no information"
            )


def wheel_increments(
    d_left: FloatArray, d_right: FloatArray, wheel_base: float
) -> tuple[FloatArray, FloatArray]:
    """Distance ``ds`` of the axle centre and heading change ``dtheta`` of each arc."""
    return 0.5 * (d_left + d_right), (d_right - d_left) / wheel_base


def _check_wheels(d_left: ArrayLike, d_right: ArrayLike) -> tuple[FloatArray, FloatArray]:
    dl = as_finite(d_left, "d_left")
    dr = as_finite(d_right, "d_right")
    if dl.shape != dr.shape:
        raise OdokitInputError(
            f"Expected `d_left` and `d_right` to have the same shape, got {dl.shape} and {dr.shape}"
        )
    return dl, dr


def arc_step(
    pose: ArrayLike, d_left: ArrayLike, d_right: ArrayLike, wheel_base: float
) -> FloatArray:
    """Pose after one constant-curvature arc, exactly.

    Parameters
    ----------
    pose : array_like, shape (3,)
        Start pose ``[x, y, theta]``.
    d_left, d_right : float
        Wheel distances of the arc, m (negative backward).
    wheel_base : float
        m.

    Returns
    -------
    ndarray, shape (3,)

    Examples
    --------
    A quarter circle of radius 1 m to the left:

    >>> import math
    >>> B = 0.4
    >>> p = arc_step([0.0, 0.0, 0.0], (1 - B / 2) * math.pi / 2, (1 + B / 2) * math.pi / 2, B)
    >>> np.round(p, 12).tolist()
    [1.0, 1.0, 1.570796326795]
    """
    p = as_pose(pose, "pose")
    dl, dr = _check_wheels(d_left, d_right)
    if dl.shape != ():
        raise OdokitInputError(f"Expected `d_left` to be a scalar, got shape {dl.shape}")
    b = as_positive_scalar(wheel_base, "wheel_base")
    with overflow_guard():
        ds, dth = wheel_increments(dl, dr, b)
        chord = ds * sinc(0.5 * dth)
        phi = p[2] + 0.5 * dth
        out = np.array([p[0] + chord * np.cos(phi), p[1] + chord * np.sin(phi), p[2] + dth])
    check_headings(
        np.atleast_1d(dth),
        np.array([p[2], out[2]]),
        named("pose", "d_left", "d_right", "wheel_base"),
    )
    return finite_result(out, "pose", "`pose`, `d_left`, `d_right` and `wheel_base`")


def arc_input_jacobians(
    heading0: FloatArray, ds: FloatArray, dth: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """World-frame derivatives of arc end poses w.r.t. the arcs' length and turn.

    For arcs starting at headings ``heading0`` with lengths ``ds`` and turns ``dth`` (any
    shape): ``d pose_end / d ds`` and ``d pose_end / d dth``, each of shape (..., 3).
    A wheel-distance error maps through ``d ds = (e_L + e_R) / 2``,
    ``d dth = (e_R - e_L) / B``.
    """
    h = 0.5 * dth
    sh = sinc(h)
    chord = ds * sh
    phi = heading0 + h
    c, s = np.cos(phi), np.sin(phi)
    dchord = 0.5 * ds * dsinc(h)
    zero = np.zeros_like(chord)
    j_ds = np.stack((sh * c, sh * s, zero), axis=-1)
    j_dth = np.stack(
        (dchord * c - 0.5 * chord * s, dchord * s + 0.5 * chord * c, zero + 1.0), axis=-1
    )
    return j_ds, j_dth


def arc_wheel_jacobians(
    heading0: FloatArray, ds: FloatArray, dth: FloatArray, wheel_base: float
) -> FloatArray:
    """World-frame ``d pose_end / d (d_left, d_right)`` of arcs, shape (..., 3, 2).

    The chain rule through ``ds = (d_left + d_right) / 2``, ``dth = (d_right - d_left) / B``
    applied to :func:`arc_input_jacobians`.
    """
    j_ds, j_dth = arc_input_jacobians(heading0, ds, dth)
    j_left = 0.5 * j_ds - j_dth / wheel_base
    j_right = 0.5 * j_ds + j_dth / wheel_base
    out: FloatArray = np.stack((j_left, j_right), axis=-1)
    return out


def transport(jac: FloatArray, dx: ArrayLike, dy: ArrayLike) -> FloatArray:
    """``Phi J``: columns of pose perturbations ``jac`` (..., 3, m) carried across moves.

    ``Phi = [[1, 0, -dy], [0, 1, dx], [0, 0, 1]]`` for a move by ``(dx, dy)`` (Kelly's
    transition matrix; a heading error ``e`` displaces the end by ``e (-dy, dx)``).
    """
    out = np.array(jac, dtype=float)
    h = out[..., 2, :]
    out[..., 0, :] -= np.asarray(dy)[..., None] * h
    out[..., 1, :] += np.asarray(dx)[..., None] * h
    return out


def arc_jacobians(
    pose: ArrayLike, d_left: ArrayLike, d_right: ArrayLike, wheel_base: float
) -> tuple[FloatArray, FloatArray]:
    """Jacobians of :func:`arc_step`.

    Returns
    -------
    J_out_pose : ndarray, shape (3, 3)
        ``d pose1 / d pose0``: the transition matrix of the arc
        ``[[1, 0, -(y1 - y0)], [0, 1, x1 - x0], [0, 0, 1]]`` (Kelly's Phi, Chong & Kleeman
        eq. 21 with k = 1).
    J_out_wheels : ndarray, shape (3, 2)
        ``d pose1 / d (d_left, d_right)``.
    """
    p = as_pose(pose, "pose")
    dl, dr = _check_wheels(d_left, d_right)
    b = as_positive_scalar(wheel_base, "wheel_base")
    p1 = arc_step(p, dl, dr, b)
    with overflow_guard():  # checked below: one clear error, never inf or NaN
        ds, dth = wheel_increments(dl, dr, b)
        j_pose = transport(np.eye(3), p1[0] - p[0], p1[1] - p[1])  # eq. 21
        j_wheels = arc_wheel_jacobians(p[2], ds, dth, b)
    names = named("pose", "d_left", "d_right", "wheel_base")
    return finite_result(j_pose, "Jacobian", names), finite_result(j_wheels, "Jacobian", names)


def integrate(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
) -> FloatArray:
    """Poses before the first and after every sample, by exact arcs.

    Parameters
    ----------
    d_left, d_right : array_like, shape (N,)
        Per-sample wheel distances, m.
    wheel_base : float
    pose0 : array_like, shape (3,)

    Returns
    -------
    ndarray, shape (N + 1, 3)
        ``[x, y, theta]``; ``theta`` accumulated, not wrapped.
    """
    dl, dr = _check_wheels(d_left, d_right)
    if dl.ndim != 1:
        raise OdokitInputError(f"Expected `d_left` to have shape (N,), got {dl.shape}")
    b = as_positive_scalar(wheel_base, "wheel_base")
    p0 = as_pose(pose0)
    with overflow_guard():
        dth = (dr - dl) / b
        check_headings(dth, np.array([p0[2]]), named("d_left", "d_right", "wheel_base"))
        out = integrate_unchecked(dl, dr, b, p0)
    check_headings(dth, out[:, 2], named("pose0", "d_left", "d_right", "wheel_base"))
    return finite_result(out, "pose", "`pose0`, `d_left`, `d_right` and `wheel_base`")


def integrate_unchecked(dl: FloatArray, dr: FloatArray, b: float, pose0: FloatArray) -> FloatArray:
    ds, dth = wheel_increments(dl, dr, b)
    n = ds.shape[0]
    # Running sums that start from the initial pose add in exactly the order of a
    # sample-by-sample composition, so the two agree to the last bit.
    theta = np.empty(n + 1)
    theta[0] = pose0[2]
    theta[1:] = dth
    np.cumsum(theta, out=theta)
    chord = ds * sinc(0.5 * dth)
    phi = theta[:-1] + 0.5 * dth
    x = np.empty(n + 1)
    y = np.empty(n + 1)
    x[0], y[0] = pose0[0], pose0[1]
    np.multiply(chord, np.cos(phi), out=x[1:])
    np.multiply(chord, np.sin(phi), out=y[1:])
    np.cumsum(x, out=x)
    np.cumsum(y, out=y)
    return np.stack((x, y, theta), axis=-1)

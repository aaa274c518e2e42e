"""Kelly 2002, section 5: closed forms on straight and constant-curvature paths, re-derived.

The paths start at the origin heading along +x and are driven at constant speed ``V``:
the line ``x = s``; the arc of radius ``R`` (signed, > 0 turning left) through the angle
``theta = s / R``, ``x = R sin theta``, ``y = R (1 - cos theta)``. Error sources as in
Kelly's Table 1: encoder ``sigma_vv = alpha |V|`` (so ``alpha`` per metre of path), gyro
``sigma_gg`` (rad^2/s), their cross density ``sigma_vg`` (m rad/s; Kelly takes it 0),
compass ``sigma_tt`` (rad^2 s). Each function returns the input response; add the
initial-condition response ``Phi P(0) Phi^T`` separately.

Derivation: Kelly's eq. 11 (integrated heading) or eq. 10 (direct heading) with
``dtau = R dphi / V`` along the arc; the integrals of products of ``cos phi``, ``sin phi``,
``Delta x = R (sin theta - sin phi)`` and ``Delta y = R (cos phi - cos theta)`` over
``phi`` in [0, theta] give the moment matrices below, checked against the general engine
and against quadrature in ``tests/core/test_kelly_closed.py``.

Errata of the printed text (as extracted; see also ``TABLE2_ERRATA``):

* Table 2, ``M12[0, 0]`` is printed ``-R (theta + s2theta/2)``; it is
  ``-R (theta - sin(2 theta)/2)``.
* Table 2, ``M22[0, 1]`` is printed without the factor ``R`` that ``M22[1, 0]`` has; both
  are ``R [theta sin(2 theta)/2 + (3/2) cos(2 theta)/2 - cos theta + 1/4]``.
* Eq. 14 (direct heading, arc): the compass term ``|V| sigma_tt [...]`` lacks the factor
  ``R / 2``: it is ``|V| sigma_tt (R / 2) [[theta - s2theta/2, -s^2theta], [-s^2theta,
  theta + s2theta/2]]`` (dimensionally, ``|V| sigma_tt`` alone is m rad^2, not m^2).
* ``M11``, the other cells of ``M12`` and ``M22``, eq. 13, eq. 15 and the straight-line
  integrated-heading solution check out as printed (``s^2theta`` read as ``sin^2 theta``,
  ``s2theta`` as ``sin 2 theta``, ``s theta^2`` in ``M12`` as ``sin^2 theta``).
"""

from __future__ import annotations

import numpy as np

from odokit.core.checks import FloatArray

__all__ = [
    "TABLE2_ERRATA",
    "arc_direct",
    "arc_integrated",
    "line_direct",
    "line_integrated",
    "moment_matrices",
]

TABLE2_ERRATA = (
    "M12[0,0]: printed -R(theta + sin(2 theta)/2); correct -R(theta - sin(2 theta)/2)",
    "M22[0,1]: printed without the factor R; correct R[theta sin(2theta)/2 + 3/4 cos(2theta) "
    "- cos(theta) + 1/4], equal to M22[1,0]",
    "eq. 14: the compass term lacks R/2: |V| sigma_tt R/2 [[theta - sin(2theta)/2, "
    "-sin^2 theta], [-sin^2 theta, theta + sin(2theta)/2]]",
)


def moment_matrices(radius: float, theta: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Kelly's Table 2, corrected: ``M11``, ``M12``, ``M22`` for an arc of radius ``radius``
    through ``theta`` (3 x 3 each). The integrated-heading solution on the arc is
    ``(alpha R / 2) M11 + (sigma_vg / omega) M12 + (sigma_gg R / omega) M22``."""
    r, t = float(radius), float(theta)
    s, c = np.sin(t), np.cos(t)
    s2, c2 = np.sin(2 * t), np.cos(2 * t)
    m11 = np.array([[t + s2 / 2, s * s, 0.0], [s * s, t - s2 / 2, 0.0], [0.0, 0.0, 0.0]])
    x12 = 0.5 * r * (s * s - (c - 1.0) ** 2)
    m12 = np.array(
        [
            [-r * (t - s2 / 2), x12, s],  # printed: -R(theta + s2theta/2)
            [x12, r * (-t + 2 * s - s2 / 2), 1.0 - c],
            [s, 1.0 - c, 0.0],
        ]
    )
    xy = r * (t * s2 / 2 + 1.5 * c2 / 2 - c + 0.25)  # printed without R in [0, 1]
    m22 = np.array(
        [
            [r * (t * (1 + c2 / 2) - 1.5 * s2 / 2), xy, -(s - t * c)],
            [xy, r * (t * (1 - c2 / 2) + 1.5 * s2 / 2 - 2 * s), t * s + c - 1.0],
            [-(s - t * c), t * s + c - 1.0, t / r],
        ]
    )
    return m11, m12, m22


def line_integrated(s: float, t: float, alpha: float, sigma_gg: float) -> FloatArray:
    """Straight line, integrated heading (Kelly section 5.1): length ``s``, duration ``t``."""
    return np.array(
        [
            [alpha * s, 0.0, 0.0],
            [0.0, sigma_gg * s * s * t / 3, sigma_gg * s * t / 2],
            [0.0, sigma_gg * s * t / 2, sigma_gg * t],
        ]
    )


def arc_integrated(
    radius: float,
    theta: float,
    speed: float,
    alpha: float,
    sigma_gg: float,
    sigma_vg: float = 0.0,
) -> FloatArray:
    """Arc, integrated heading (Kelly eq. 15, with the cross term): ``omega = V / R``."""
    m11, m12, m22 = moment_matrices(radius, theta)
    omega = speed / radius
    out: FloatArray = (
        alpha * radius / 2 * m11 + sigma_vg / omega * m12 + sigma_gg * radius / omega * m22
    )
    return out


def line_direct(s: float, speed: float, alpha: float, sigma_tt: float) -> FloatArray:
    """Straight line, direct heading (Kelly eq. 13), position block 2 x 2."""
    return np.array([[alpha * s, 0.0], [0.0, abs(speed) * sigma_tt * s]])


def arc_direct(
    radius: float, theta: float, speed: float, alpha: float, sigma_tt: float
) -> FloatArray:
    """Arc, direct heading (Kelly eq. 14 with the missing ``R / 2``), 2 x 2."""
    s2, sq = np.sin(2 * theta), np.sin(theta) ** 2
    enc = np.array([[theta + s2 / 2, sq], [sq, theta - s2 / 2]])
    comp = np.array([[theta - s2 / 2, -sq], [-sq, theta + s2 / 2]])
    out: FloatArray = alpha * radius / 2 * enc + abs(speed) * sigma_tt * radius / 2 * comp
    return out

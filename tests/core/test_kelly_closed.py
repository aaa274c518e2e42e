"""Kelly section 5 closed forms: re-derived, checked against quadrature and the engine."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from odokit.core.kelly import (
    CorrelatedEncoderGyro,
    EncoderNoise,
    GyroNoise,
    Trajectory,
    propagate,
    propagate_direct,
)
from odokit.core.kelly.closed_form import (
    arc_direct,
    arc_integrated,
    line_direct,
    line_integrated,
    moment_matrices,
)
from references import relerr


def quad_moments(r: float, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The moment matrices by quadrature over phi in [0, theta] (Kelly eq. 11, dtau = R dphi/V)."""

    def gs(p: float) -> np.ndarray:
        return np.array([np.cos(p), np.sin(p), 0.0])

    def gt(p: float) -> np.ndarray:
        return np.array([-r * (np.cos(p) - np.cos(theta)), r * (np.sin(theta) - np.sin(p)), 1.0])

    def integral(f) -> np.ndarray:  # type: ignore[no-untyped-def]
        def cell(i: int, j: int) -> float:
            return float(quad(lambda p: f(p)[i, j], 0, theta, limit=200, epsabs=1e-13)[0])

        return np.array([[cell(i, j) for j in range(3)] for i in range(3)])

    m11 = 2 * integral(lambda p: np.outer(gs(p), gs(p)))
    m12 = integral(lambda p: np.outer(gs(p), gt(p)) + np.outer(gt(p), gs(p)))
    m22 = integral(lambda p: np.outer(gt(p), gt(p))) / r
    return m11, m12, m22


@pytest.mark.parametrize(("r", "theta"), [(2.0, 0.7), (1.5, 4.0), (-3.0, -2.0), (0.5, 20.0)])
def test_moment_matrices_against_quadrature(r: float, theta: float) -> None:
    for ours, ref in zip(moment_matrices(r, theta), quad_moments(r, theta), strict=True):
        np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_printed_table2_cells_are_wrong() -> None:
    r, t = 2.0, 0.7
    _, m12, m22 = quad_moments(r, t)
    printed_m12_00 = -r * (t + np.sin(2 * t) / 2)
    assert abs(printed_m12_00 - m12[0, 0]) > 0.1 * abs(m12[0, 0])
    printed_m22_01 = t * np.sin(2 * t) / 2 + 1.5 * np.cos(2 * t) / 2 - np.cos(t) + 0.25
    assert abs(printed_m22_01 - m22[0, 1]) > 0.1 * abs(m22[0, 1])
    assert printed_m22_01 * r == pytest.approx(m22[0, 1], rel=1e-9)


def arc_trajectory(radius: float, theta: float, speed: float, n: int = 1) -> Trajectory:
    s = radius * theta
    return Trajectory.from_increments(np.full(n, s / n), np.full(n, theta / n), speed=speed)


@pytest.mark.parametrize(("radius", "theta"), [(2.0, 0.7), (1.0, 6.0), (-4.0, -1.5)])
@pytest.mark.parametrize("pieces", [1, 7])
def test_arc_integrated_matches_engine(radius: float, theta: float, pieces: int) -> None:
    v, alpha, gg, rho = 0.8, 2e-4, 3e-5, 0.4
    tr = arc_trajectory(radius, theta, v, pieces)
    sources = CorrelatedEncoderGyro(alpha, gg, rho)
    # the cross density: rho sqrt(alpha |V| sigma_gg) per unit time
    vg = rho * np.sqrt(alpha * abs(v) * gg)
    closed = arc_integrated(radius, theta, v, alpha, gg, vg)
    assert relerr(propagate(tr, sources).cov, closed) < 1e-12
    assert (
        relerr(
            propagate(tr, EncoderNoise(alpha) + GyroNoise(gg)).cov,
            arc_integrated(radius, theta, v, alpha, gg),
        )
        < 1e-12
    )


def test_line_integrated_matches_engine() -> None:
    s, v, alpha, gg = 5.0, 0.5, 1e-4, 2e-5
    tr = Trajectory.from_increments([s / 3] * 3, [0.0] * 3, speed=v)
    closed = line_integrated(s, s / v, alpha, gg)
    assert relerr(propagate(tr, EncoderNoise(alpha) + GyroNoise(gg)).cov, closed) < 1e-13


@pytest.mark.parametrize(("radius", "theta"), [(3.0, 0.7), (-1.0, -5.0)])  # R/2 != 1
def test_direct_heading_closed_forms(radius: float, theta: float) -> None:
    v, alpha, ct = 0.7, 2e-4, 5e-5
    tr = arc_trajectory(radius, theta, v, 5)
    ours = propagate_direct(tr, alpha, ct).cov[:2, :2]
    assert relerr(ours, arc_direct(radius, theta, v, alpha, ct)) < 1e-12
    line = Trajectory.from_increments([1.0, 2.0], [0.0, 0.0], speed=v)
    assert (
        relerr(propagate_direct(line, alpha, ct).cov[:2, :2], line_direct(3.0, v, alpha, ct))
        < 1e-13
    )
    # eq. 14 as printed (no R/2 on the compass term) is not it
    s2, sq = np.sin(2 * theta), np.sin(theta) ** 2
    printed = alpha * radius / 2 * np.array([[theta + s2 / 2, sq], [sq, theta - s2 / 2]]) + (
        abs(v) * ct * np.array([[theta - s2 / 2, -sq], [-sq, theta + s2 / 2]])
    )
    assert relerr(printed, ours) > 0.05

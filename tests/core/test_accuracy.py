"""arc_covariance against a high-precision reference at every curvature (issue: 1e-9)."""

from __future__ import annotations

import itertools

import mpmath as mp
import numpy as np
import pytest

from odokit import arc_covariance, spot_turn_covariance, straight_line_covariance
from odokit.core.chong_kleeman import eq25_printed
from references import eq25_mp, kelly_fine_step, line_mp, relerr

KL, KR = 0.003, 0.002


def reference(left: float, right: float, b: float, t0: float) -> np.ndarray:
    with mp.workdps(130):  # eq. 25 cancels as ((L + R) / (L - R))^3: 1e60 at worst here
        if left == right:
            return line_mp(left, b, KL, KR, t0)
        return eq25_mp(left, right, b, KL, KR, t0)


DIFFS = [0.0, 1e-15, 1e-13, 1e-11, 1e-9, 1e-7, 1e-5, 1e-3, 0.1, 1.0, 10.0, 1e3]
LENGTHS = [1e-9, 1e-6, 1e-3, 1.0, 1e2, 1e5]


@pytest.mark.parametrize(("diff", "length"), list(itertools.product(DIFFS, LENGTHS)))
@pytest.mark.parametrize("sense", [1.0, -1.0])  # left or right turn
@pytest.mark.parametrize("direction", [1.0, -1.0])  # forward or backward
def test_relative_error_below_1e9(
    diff: float, length: float, sense: float, direction: float
) -> None:
    left = direction * length - sense * diff / 2
    right = direction * length + sense * diff / 2
    ref = reference(left, right, 0.4, 0.7)
    ours = arc_covariance(left, right, 0.4, KL, KR, heading0=0.7)
    assert relerr(ours, ref) <= 1e-9


@pytest.mark.parametrize("angle", [1e-3, 1.0, 1e2, 1e3, 1e4, -1e4])
@pytest.mark.parametrize("length", [0.0, 1e-9, 1.0, 1e3, 1e5])
def test_large_turning_angles(angle: float, length: float) -> None:
    b = 0.1
    left, right = length - angle * b / 2, length + angle * b / 2
    ref = reference(left, right, b, -2.0)
    assert relerr(arc_covariance(left, right, b, KL, KR, heading0=-2.0), ref) <= 1e-9


def test_printed_eq25_fails_near_straight_motion() -> None:
    # NOTES.md: L near 1 m, B = 0.4 m: 3e-7 at |L - R| = 1e-4, > 300 % at 1e-6
    for diff, bad in [(1e-4, 1e-8), (1e-6, 1.0)]:
        left, right = 1.0, 1.0 + diff
        ref = reference(left, right, 0.4, 0.0)
        assert relerr(eq25_printed(left, right, 0.4, KL, KR), ref) > bad
        assert relerr(arc_covariance(left, right, 0.4, KL, KR), ref) < 1e-14


def test_reference_eq25_matches_quadrature_of_kelly() -> None:
    # the mpmath reference is itself checked against an independent integration
    for left, right, t0 in [(3.0, 1.0, 0.0), (15.0, 10.0, 0.4), (-2.0, 0.5, 1.0)]:
        _, cov = kelly_fine_step(
            np.array([[left, right]]), 0.4, KL, KR, np.array([0, 0, t0]), np.zeros((3, 3))
        )
        assert relerr(reference(left, right, 0.4, t0), cov) < 1e-12


@pytest.mark.parametrize("heading", [0.0, 0.9, -2.5])
@pytest.mark.parametrize("d", [2.0, -2.0, 1e-7])
def test_straight_line_is_eq27_rotated(heading: float, d: float) -> None:
    ours = arc_covariance(d, d, 0.4, KL, KR, heading0=heading)
    np.testing.assert_allclose(
        straight_line_covariance(d, 0.4, KL, KR, heading), ours, rtol=1e-14, atol=0
    )
    assert relerr(ours, reference(d, d, 0.4, heading)) < 1e-14


def test_eq26_as_printed_has_wrong_yy_term() -> None:
    # Printed (2, 2): |D| [sin^2/4 (kR^2+kL^2) - D/(2B) s c (kL^2-kR^2) + D^2/(3B^2) sin^2 (...)];
    # the last sin^2 must be cos^2.
    d, b, t = 2.0, 0.4, 0.6
    s, c = np.sin(t), np.cos(t)
    ks, kd = KR**2 + KL**2, KL**2 - KR**2
    printed = d * (s * s / 4 * ks - d / (2 * b) * s * c * kd + d * d / (3 * b * b) * s * s * ks)
    fixed = d * (s * s / 4 * ks - d / (2 * b) * s * c * kd + d * d / (3 * b * b) * c * c * ks)
    ours = arc_covariance(d, d, b, KL, KR, heading0=t)[1, 1]
    assert ours == pytest.approx(fixed, rel=1e-14)
    assert abs(printed - ours) > 0.1 * ours


def eq28_printed(dt: float, b: float, t0: float) -> np.ndarray:
    tk = t0 + dt
    ks, kd, sg = KR**2 + KL**2, KR**2 - KL**2, np.sign(dt)
    xx = b / 32 * (2 * dt - np.sin(2 * t0) + np.sin(2 * tk)) * ks * sg
    yy = b / 32 * (2 * dt + np.sin(2 * t0) - np.sin(2 * tk)) * ks * sg
    xy = b / 32 * (np.cos(2 * t0) - np.cos(2 * tk)) * ks * sg
    xt = kd / 4 * (np.sin(tk) - np.sin(t0)) * sg
    yt = kd / 4 * (np.cos(t0) - np.cos(tk)) * sg
    tt = abs(dt) / (2 * b) * ks
    return np.array([[xx, xy, xt], [xy, yy, yt], [xt, yt, tt]])


@pytest.mark.parametrize("dtheta", [0.3, -2.0, 40.0])
@pytest.mark.parametrize("heading0", [0.0, 1.1])
def test_turn_on_the_spot_is_eq28(dtheta: float, heading0: float) -> None:
    b = 0.4
    ours = spot_turn_covariance(dtheta, b, KL, KR, heading0)
    assert relerr(ours, eq28_printed(dtheta, b, heading0)) < 1e-13


def test_tiny_turn_on_the_spot_beats_printed_eq28() -> None:
    b, dt, t0 = 0.4, 1e-12, 1.1
    ref = reference(-dt * b / 2, dt * b / 2, b, t0)
    assert relerr(spot_turn_covariance(dt, b, KL, KR, t0), ref) < 1e-14
    assert relerr(eq28_printed(dt, b, t0), ref) > 1e-7  # the printed form cancels


def test_zero_motion_gives_zero() -> None:
    assert np.array_equal(arc_covariance(0.0, 0.0, 0.4, KL, KR), np.zeros((3, 3)))

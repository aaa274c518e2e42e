"""DiffDrive geometry and WheelNoise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odokit import DiffDrive, OdokitInputError, WheelNoise


def test_distance_per_tick_per_wheel() -> None:
    r = DiffDrive(0.2, 0.084, 0.085, ticks_per_rev=43.7 * 64)
    assert r.left_distance_per_tick == pytest.approx(math.pi * 0.084 / 2796.8, rel=1e-15)
    assert r.right_distance_per_tick == pytest.approx(math.pi * 0.085 / 2796.8, rel=1e-15)
    dl, dr = r.wheel_distances(np.array([10, -5]), np.array([0, 2796.8]))
    np.testing.assert_allclose(dl, [10 * r.left_distance_per_tick, -5 * r.left_distance_per_tick])
    assert dr[1] == pytest.approx(math.pi * 0.085)


def test_separate_right_encoder() -> None:
    r = DiffDrive(0.2, 0.1, 0.1, ticks_per_rev=1000, ticks_per_rev_right=500)
    assert r.right_distance_per_tick == pytest.approx(2 * r.left_distance_per_tick)


def test_with_parameters_is_a_copy() -> None:
    r = DiffDrive(0.2, 0.084, 0.084, 2796.8)
    r2 = r.with_parameters(wheel_base=0.21)
    assert r.wheel_base == 0.2 and r2.wheel_base == 0.21 and r2.left_diameter == 0.084


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"wheel_base": 0.0}, "`wheel_base` to be > 0"),
        ({"wheel_base": -1.0}, "`wheel_base` to be > 0"),
        ({"left_diameter": float("nan")}, "`left_diameter` to be finite"),
        ({"ticks_per_rev": 0}, "`ticks_per_rev` to be > 0"),
    ],
)
def test_bad_geometry(kwargs: dict[str, float], match: str) -> None:
    args = {
        "wheel_base": 0.2,
        "left_diameter": 0.084,
        "right_diameter": 0.084,
        "ticks_per_rev": 2796.8,
    } | kwargs
    with pytest.raises(OdokitInputError, match=match):
        DiffDrive(**args)


def test_wheel_noise() -> None:
    assert WheelNoise(0.01, 0.02).variances(-4.0, 1.0) == pytest.approx((4e-4, 4e-4))
    with pytest.raises(OdokitInputError, match="`k_left` to be >= 0"):
        WheelNoise(-0.1, 0.0)
    with pytest.raises(ValueError, match="`k_right` to be finite"):
        WheelNoise(0.0, float("inf"))


def test_mismatched_ticks() -> None:
    with pytest.raises(OdokitInputError, match="same shape"):
        DiffDrive(0.2, 0.084, 0.084, 100).wheel_distances([1, 2], [1])

"""Sensor sizing: the scale meets the bound exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odokit import OdokitInputError
from odokit.core.kelly import GyroNoise, Trajectory, WheelNoise, propagate
from odokit.core.sizing import ellipse_95_semi_major, required_scale
from odokit.core.stats import CHI2_2DOF_95

TRAJ = Trajectory.from_wheels(np.full(50, 0.1), np.full(50, 0.102), 0.4, speed=0.5)
BUDGET = WheelNoise(0.003, 0.002) + GyroNoise(1e-5)
COV0 = np.diag([1e-6, 1e-6, 1e-6])


def test_chi_square_quantile() -> None:
    from scipy.stats import chi2

    assert chi2.ppf(0.95, 2) == pytest.approx(CHI2_2DOF_95, rel=1e-12)
    assert math.sqrt(CHI2_2DOF_95) == pytest.approx(2.4477, abs=1e-4)  # GTSAM's constant


@pytest.mark.parametrize(("key", "idx"), [("max_std_x", 0), ("max_std_y", 1), ("max_std_theta", 2)])
def test_std_bounds_met_exactly(key: str, idx: int) -> None:
    bound = 0.5 * math.sqrt(propagate(TRAJ, BUDGET, COV0).cov[idx, idx])
    r = required_scale(TRAJ, BUDGET, cov0=COV0, **{key: bound})
    again = propagate(TRAJ, r.model, COV0).cov
    assert math.sqrt(again[idx, idx]) == pytest.approx(bound, rel=1e-12)
    assert r.variance_scale < 1.0
    p = r.parameters()
    assert p["k_left"] == pytest.approx(0.003 * math.sqrt(r.variance_scale), rel=1e-14)
    assert p["gyro_density"] == pytest.approx(1e-5 * r.variance_scale, rel=1e-14)


def test_ellipse_bound_met_exactly() -> None:
    r = required_scale(TRAJ, BUDGET, cov0=COV0, max_ellipse_95=0.02)
    assert ellipse_95_semi_major(propagate(TRAJ, r.model, COV0).cov) == pytest.approx(
        0.02, rel=1e-10
    )


def test_bad_requirements() -> None:
    with pytest.raises(OdokitInputError, match="exactly one of"):
        required_scale(TRAJ, BUDGET)
    with pytest.raises(OdokitInputError, match="exactly one of"):
        required_scale(TRAJ, BUDGET, max_std_x=1.0, max_std_y=1.0)
    with pytest.raises(OdokitInputError, match="initial covariance alone"):
        required_scale(TRAJ, BUDGET, cov0=np.eye(3), max_std_theta=0.1)
    with pytest.raises(OdokitInputError, match="does not affect"):
        required_scale(TRAJ, WheelNoise(0.0, 0.0), max_std_x=0.1)
    with pytest.raises(OdokitInputError, match="`max_std_x` to be > 0"):
        required_scale(TRAJ, BUDGET, max_std_x=-1.0)

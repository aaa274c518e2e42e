"""UMBmark: conventions tested on a simulated robot, the paper's eqs. 7-8, real data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odokit import DiffDrive, OdokitInputError, integrate
from odokit.calibration import umbmark as umb
from odokit.calibration.umbmark import square_moves, umbmark_from_errors

NOMINAL = DiffDrive(0.2, 0.084, 0.084, 2796.8)
SIDE = 1.7


def drive_square(true: DiffDrive, believed: DiffDrive, sense: str) -> np.ndarray:
    """The robot steers a square by its odometry (``believed`` parameters); returns the
    true end pose minus the odometry's (which is the start, closed square)."""
    m = square_moves(SIDE, believed.wheel_base, sense)
    # commanded odometry distances -> ticks -> true wheel distances
    tl = m[:, 0] / believed.left_distance_per_tick
    tr = m[:, 1] / believed.right_distance_per_tick
    dl, dr = true.wheel_distances(tl, tr)
    odo_end = integrate(m[:, 0], m[:, 1], believed.wheel_base)[-1]
    return integrate(dl, dr, true.wheel_base)[-1] - odo_end


def test_coefficients_reproduce_paper_eqs_7_8() -> None:
    """x_cw + x_ccw = -4 L alpha, y_cw - y_ccw = -4 L alpha; x_cw - x_ccw = -4 L beta,
    y_cw + y_ccw = -4 L beta: the paper's eqs. 7-8 hold in odokit's conventions."""
    a = umb._coefficients(SIDE, 0.2)
    alpha, beta = 0.01, -0.02
    xcw, ycw, xccw, yccw = a @ [alpha, beta]
    assert xcw + xccw == pytest.approx(-4 * SIDE * alpha, rel=1e-9)
    assert ycw - yccw == pytest.approx(-4 * SIDE * alpha, rel=1e-9)
    assert xcw - xccw == pytest.approx(-4 * SIDE * beta, rel=1e-9)
    assert ycw + yccw == pytest.approx(-4 * SIDE * beta, rel=1e-9)


def calibrate_simulated(ratio: float, base: float):  # type: ignore[no-untyped-def]
    d = 0.084
    true = DiffDrive(base, d * 2 / (1 + ratio), d * 2 * ratio / (1 + ratio), 2796.8)
    ecw = drive_square(true, NOMINAL, "cw")[None, :]
    eccw = drive_square(true, NOMINAL, "ccw")[None, :]
    return true, umbmark_from_errors(ecw, eccw, NOMINAL, SIDE)


@pytest.mark.parametrize(("ratio", "base"), [(1.004, 0.203), (0.995, 0.198), (1.0, 0.2015)])
def test_simulated_robot_is_corrected_to_first_order(ratio: float, base: float) -> None:
    true, res = calibrate_simulated(ratio, base)

    def miss(r: DiffDrive) -> float:
        return max(
            abs(r.wheel_base / true.wheel_base - 1),
            abs(
                r.right_diameter / r.left_diameter / (true.right_diameter / true.left_diameter) - 1
            ),
        )

    # first order: the parameters' remaining error is quadratic in the robot's error
    _, half = calibrate_simulated(1 + (ratio - 1) / 2, 0.2 + (base - 0.2) / 2)
    eps = max(abs(ratio - 1), abs(base / 0.2 - 1))
    assert miss(res.robot) < 10 * eps**2
    true_half = DiffDrive(0.2 + (base - 0.2) / 2, 1, 1 + (ratio - 1) / 2, 1)
    m_half = max(
        abs(half.robot.wheel_base / true_half.wheel_base - 1),
        abs(half.robot.right_diameter / half.robot.left_diameter / true_half.right_diameter - 1),
    )
    assert 0.15 < m_half / miss(res.robot) < 0.35  # halving the error quarters what is left
    # driving again with the corrected parameters: the systematic error nearly vanishes
    after = max(np.hypot(*drive_square(true, res.robot, s)[:2]) for s in ("cw", "ccw"))
    assert after < 0.05 * res.emax_before
    assert res.e_b == pytest.approx((math.pi / 2) / (math.pi / 2 - res.alpha))


def test_one_sense_only_is_an_error() -> None:
    with pytest.raises(OdokitInputError, match="both senses: got 2 clockwise and 0"):
        umbmark_from_errors(np.zeros((2, 3)), np.zeros((0, 3)), NOMINAL, SIDE)


def test_real_squares() -> None:
    """The 1.7 m square sets with the nominal parameters (bundled OptiOdom data)."""
    from odokit.calibration.umbmark import umbmark
    from odokit.io.optiodom import bundled_set_dirs, read_set

    runs = [r for d in bundled_set_dirs("square") for r in read_set(d).runs]
    assert len(runs) == 16
    res = umbmark(runs, NOMINAL, side=SIDE)
    assert res.emax_before == pytest.approx(0.102, abs=0.001)
    assert res.emax_after is not None and res.emax_after < 0.1 * res.emax_before
    assert res.robot.wheel_base == pytest.approx(0.2018, abs=1e-4)

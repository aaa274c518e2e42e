"""Regression tests of issue 13 (reliability), cause 5 and its kin: finite inputs whose
result overflows float64, or whose heading is beyond the bound where its sine and cosine
still mean something, are refused in the core naming the inputs, never turned into NaN;
on every engine, the estimator and the EKF (which keep their state), and on the command
line as one error line."""

from __future__ import annotations

import numpy as np
import pytest

from input_helpers import assert_one_error_line, cli
from odokit import OdokitInputError, arc_covariance, classical_predict, dead_reckon, propagate_arc
from odokit.core.error_model import WheelNoise
from odokit.core.exact import exact_moments
from odokit.core.kelly import (
    ErrorModel,
    GyroNoise,
    initial_response,
    propagate,
    propagate_direct,
)
from odokit.core.kinematics import MAX_HEADING, integrate
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.core.sizing import required_scale
from odokit.core.systematic import SystematicErrors, pose_error, sensitivities
from odokit.core.trajectory import Trajectory
from references import relerr

ROBOT = DiffDrive(0.2, 0.084, 0.085, 2796.8)
NOISE = WheelNoise(1e-3, 2e-3)


# ----------------------------------------------------------------------- cause 5: overflow
OVERFLOWS = [
    (lambda: dead_reckon([3.0], [1.0], 0.4, 1e300, 0.0), "finite covariance"),
    (lambda: dead_reckon([1e300], [1e300], 0.4, 1e-3, 1e-3), "finite covariance"),
    (lambda: dead_reckon([3.0], [1.0], 1e-300, 1e-3, 1e-3), "heading change within"),
    (lambda: dead_reckon([1e308, 1e308], [1e308, 1e308], 0.4), "finite pose"),
    (lambda: integrate([1e308, 1e308], [1e308, 1e308], 0.4), "finite pose"),
    (lambda: arc_covariance(3.0, 1.0, 0.4, 1e300, 0.0), "finite covariance"),
    (lambda: arc_covariance(1e300, 1e300, 0.4, 1e-3, 0.0), "finite covariance"),
    (lambda: propagate_arc([0, 0, 0], np.eye(3) * 1e300, 1e10, 1e10, 0.4), "finite cov"),
    (lambda: classical_predict([3.0], [1.0], 1e-300, 1e-3, 1e-3), "finite covariance"),
    (lambda: classical_predict([1e300], [1e300], 0.4, 1e-3, 1e-3), "finite covariance"),
    (lambda: exact_moments([3.0], [1.0], 0.4, 1e300, 0.0), "heading standard deviation"),
    (lambda: exact_moments([3.0], [1.0], 1e-300, 1e-3, 0.0), "heading standard deviation"),
    (lambda: exact_moments([1e300], [1e300], 0.4, 1e-3, 0.0), "heading standard deviation"),
]


@pytest.mark.parametrize(("call", "match"), OVERFLOWS)
def test_overflow_is_refused_by_the_core_naming_the_inputs(call, match) -> None:  # type: ignore[no-untyped-def]
    # warnings are errors in the test run: a RuntimeWarning would fail this test too
    with pytest.raises(OdokitInputError, match=match) as exc:
        call()
    assert "`wheel_base`" in str(exc.value)


def test_large_but_representable_results_are_computed_exactly() -> None:
    """Refusing is for overflow only: k = 1e100 scales the covariance by exactly 1e200."""
    moves = (np.array([3.0, 0.5]), np.array([1.0, 2.0]))
    one = dead_reckon(*moves, 0.4, 1.0, 2.0).cov
    big = dead_reckon(*moves, 0.4, 1e100, 2e100).cov
    assert relerr(big / 1e200, one) < 1e-14
    ex1, exb = (exact_moments(*moves, 0.4, k, 2 * k) for k in (1e-3, 1e-3))
    assert np.all(np.isfinite(exb.cov)) and np.array_equal(ex1.cov, exb.cov)


@pytest.mark.parametrize("model", ["first-order", "classical", "exact"])
@pytest.mark.parametrize(
    "flags",
    [
        ("--wheel-base", "0.4", "--k-left", "1e300", "--move", "3,1"),
        ("--wheel-base", "0.4", "--k-left", "1e-3", "--move", "1e300,1e300"),
        ("--wheel-base", "1e-300", "--k-left", "1e-3", "--move", "3,1"),
    ],
)
def test_cli_predict_overflow_is_one_error_line(
    capsys: pytest.CaptureFixture[str], model: str, flags: tuple[str, ...]
) -> None:
    assert_one_error_line(*cli(capsys, "predict", *flags, "--model", model, "--json"))


def test_cli_simulate_overflow_is_one_error_line(capsys: pytest.CaptureFixture[str]) -> None:
    args = ("--wheel-base", "0.4", "--k-left", "1e-3", "--move", "1e300,1e300")
    status, out, err = cli(
        capsys, "simulate", *args, "--runs", "10", "--partitions", "10", "--seed", "1"
    )
    assert_one_error_line(status, out, err)
    assert "finite" in err


# --------------------------------------- cause 5 continued: overflow in the other engines
def _wheels(d_left: float, d_right: float, b: float, **kw: float) -> Trajectory:
    return Trajectory.from_wheels([d_left], [d_right], b, **kw)  # type: ignore[arg-type]


ENGINE_OVERFLOWS = [  # (call, names the message must contain)
    # systematic errors: a tiny or subnormal wheel base, a huge move, a huge parameter error
    (lambda: sensitivities(Trajectory.from_wheels([0, 0], [0, 1], 5.6e-168)), ["wheel_base"]),
    (lambda: sensitivities(_wheels(1.0, 1.0, 1e-320)), ["wheel_base", "d_left"]),
    (lambda: pose_error(_wheels(1e300, 1e300, 0.4), SystematicErrors(0.1)), ["d_left"]),
    (
        lambda: pose_error(_wheels(1.0, 1.1, 0.4), SystematicErrors(left_scale=1e308)),
        ["left_scale", "wheel_base"],
    ),
    # sizing: a subnormal wheel base; a bound whose square overflows
    (
        lambda: required_scale(_wheels(1.0, 1.0, 1e-320), WheelNoise(0.01, 0.0), max_std_x=0.1),
        ["wheel_base", "k_left"],
    ),
    (
        lambda: required_scale(_wheels(1.0, 1.0, 0.4), WheelNoise(0.01, 0.0), max_std_x=1e200),
        ["max_std_x"],
    ),
    (
        lambda: required_scale(
            _wheels(1.0, 1.0, 0.4), WheelNoise(1e-160, 0.0), max_ellipse_95=1e150
        ),
        ["max_ellipse_95", "k_left"],
    ),
    # Kelly's engine: extreme densities, durations, wheel noise; a huge cov0 moved far
    (
        lambda: propagate(_wheels(1.0, 2.0, 0.4, speed=1e-300), GyroNoise(1e300)),
        ["gyro_density", "speed", "wheel_base"],
    ),
    (
        lambda: propagate(_wheels(1.0, 1.0, 1e-300), WheelNoise(1e150, 0.0)),
        ["k_left", "wheel_base"],
    ),
    (lambda: _wheels(1.0, 2.0, 0.4, speed=1e-320), ["speed"]),
    (
        lambda: propagate(_wheels(1e10, 1e10, 0.4), ErrorModel(), np.eye(3) * 1e300),
        ["cov0", "d_left"],
    ),
    (lambda: initial_response(_wheels(1e10, 1e10, 0.4), np.eye(3) * 1e300), ["cov0"]),
    (lambda: propagate_direct(_wheels(1e10, 1e10, 0.4), encoder_alpha=1e300), ["encoder_alpha"]),
]


@pytest.mark.parametrize(("call", "names"), ENGINE_OVERFLOWS)
def test_engine_overflow_is_refused_naming_the_inputs(call, names) -> None:  # type: ignore[no-untyped-def]
    # a finite result, or (the tiny wheel base's turn) a heading within the bound
    with pytest.raises(OdokitInputError, match=r"to give (a finite|every heading)") as exc:
        call()
    assert all(f"`{n}`" in str(exc.value) for n in names), str(exc.value)


def test_direct_heading_still_refuses_zero_durations_while_moving() -> None:
    traj = Trajectory.from_wheels([1.0], [1.0], 0.4, dt=[0.0])
    with pytest.raises(OdokitInputError, match="`compass_density` needs sample durations > 0"):
        propagate_direct(traj, compass_density=1.0)


# ------------------------------------ cause 11 continued: the estimator refuses, unchanged
@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0.1, 1e300, 1e300), "`d_left`, `d_right`"),  # the covariance overflows
        ((1e-320, 1.0, 1.1), "`dt`"),  # the twist divides by dt^2 == 0.0
        ((0.1, 1e200, -1e200), "within \\+-2\\*\\*32 rad"),  # a meaningless heading
    ],
)
@pytest.mark.parametrize("quantization", [False, True])
def test_estimator_refuses_overflow_and_keeps_its_state(
    args: tuple[float, float, float], match: str, quantization: bool
) -> None:
    est = OdometryEstimator(ROBOT, NOISE, quantization=quantization)
    est.update_distances(0.1, 1.0, 1.1)
    before = (est.pose, est.cov, est.twist, est.twist_cov)
    with pytest.raises(OdokitInputError, match=match):
        est.update_distances(*args)
    after = (est.pose, est.cov, est.twist, est.twist_cov)
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
    est.update_distances(0.1, 1.0, 1.1)  # and it goes on
    assert np.all(np.isfinite(est.cov))


# ----------------------------------------- heading bound: sin and cos must mean something
def test_heading_bound_is_where_rounding_stays_below_5e_7_rad() -> None:
    assert MAX_HEADING == 2.0**32
    assert np.spacing(MAX_HEADING) / 2 <= 2.0**-21 < 5e-7


@pytest.mark.parametrize(
    ("call", "names"),
    [
        (lambda: Trajectory.from_wheels([1e200], [-1e200], 0.4), "`d_left`, `d_right`"),
        (lambda: Trajectory.from_wheels([0.0], [1.0], 1e-10), "`wheel_base`"),
        (lambda: Trajectory.from_wheels([1.0], [1.0], 0.4, (0, 0, 1e20)), "`pose0`"),
        (lambda: Trajectory.from_increments([1.0], [2.0**32 * 1.5]), "`dtheta`"),
        (lambda: Trajectory.from_increments([1.0] * 3, [2.0**31] * 3), "`dtheta`"),
    ],
)
def test_heading_beyond_the_bound_is_refused(call, names) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(OdokitInputError, match="within \\+-2\\*\\*32 rad") as exc:
        call()
    assert names in str(exc.value)


def test_heading_at_the_bound_is_accepted() -> None:
    t = Trajectory.from_increments([1.0, 1.0], [2.0**31, 2.0**31])
    assert t.poses[-1, 2] == MAX_HEADING
    r = propagate(t, ErrorModel(), np.eye(3) * 1e-6)
    assert np.all(np.isfinite(r.cov))


def test_first_order_refuses_meaningless_headings_and_huge_cov0() -> None:
    """The heading bound holds on the first-order path too (arc_step, integrate,
    dead_reckon), and a cov0 near the float64 limit is checked without overflowing."""
    from odokit import arc_step, dead_reckon, integrate

    with pytest.raises(OdokitInputError, match="heading change within"):
        arc_step([0.0, 0.0, 0.0], 1e200, -1e200, 0.4)
    with pytest.raises(OdokitInputError, match="heading within"):
        arc_step([0.0, 0.0, 1e20], 1.0, 1.0, 0.4)
    with pytest.raises(OdokitInputError, match="`d_left`, `d_right` and `wheel_base`"):
        integrate([1e200], [-1e200], 0.4)
    with pytest.raises(OdokitInputError, match="heading change within"):
        dead_reckon([1e200], [-1e200], 0.4, 0.01, 0.01)
    huge = np.diag([1e308, 1e308, 1e308])
    with pytest.raises(OdokitInputError, match="cov0"):
        dead_reckon([1.0], [2.0], 0.4, 0.0, 0.0, cov0=huge)
    # at the bound itself a heading is accepted, and an ordinary move is unchanged
    ok = arc_step([0.0, 0.0, MAX_HEADING - 1.0], 1.0, 1.0, 0.4)
    assert ok[2] == MAX_HEADING - 1.0

"""Trajectory calibration and the noise fit: simulated robots with known truth, real runs."""

from __future__ import annotations

import numpy as np
import pytest

from odokit import DiffDrive, OdokitInputError, dead_reckon, integrate
from odokit.calibration.noise import fit_noise, group_from_runs
from odokit.calibration.trajectory import calibrate_trajectory
from odokit.core.montecarlo import simulate
from odokit.io.optiodom import OptiOdomRun

NOMINAL = DiffDrive(0.2, 0.084, 0.084, 2796.8)
TRUE = DiffDrive(0.2031, 0.0843, 0.0836, 2796.8)


def synthetic_run(seed: int, closed: bool = False) -> OptiOdomRun:
    """A run of the TRUE robot with ground truth (1 mm noise). Open: ticks of a smooth
    path. Closed: the robot steers a square (side and sense varying with the seed) by its
    nominal odometry, UMBmark-style, so its odometry closes exactly and the truth not."""
    rng = np.random.default_rng(seed)
    if closed:
        side = 1.0 + 0.4 * seed
        q = np.pi / 2 * NOMINAL.wheel_base / 2 * (-1) ** seed
        leg = [(side / 100, side / 100)] * 100
        turn = [(-q / 20, q / 20)] * 20
        m = np.array((leg + turn) * 4)
        tl = m[:, 0] / NOMINAL.left_distance_per_tick
        tr = m[:, 1] / NOMINAL.right_distance_per_tick
        dl, dr = TRUE.wheel_distances(tl, tr)
    else:
        n = 800
        tt = np.arange(1, n + 1) * 0.05
        v = 0.3 + 0.1 * np.sin(tt / 3 + seed)
        w = 0.6 * np.sin(tt / 2 + 2 * seed)
        ds, dth = v * 0.05, w * 0.05
        dl, dr = ds - dth * TRUE.wheel_base / 2, ds + dth * TRUE.wheel_base / 2
        tl, tr = dl / TRUE.left_distance_per_tick, dr / TRUE.right_distance_per_tick
    n = dl.shape[0]
    gt = integrate(dl, dr, TRUE.wheel_base)
    gt[1:] += rng.normal(0, [1e-3, 1e-3, 2e-3], size=(n, 3))
    return OptiOdomRun(f"sim{seed}", np.arange(n + 1) * 0.05, gt, tl, tr)


def test_trajectory_calibration_recovers_a_known_robot() -> None:
    runs = [synthetic_run(s) for s in range(4)]
    cal = calibrate_trajectory(runs, NOMINAL, k=(1e-4, 1e-4))
    assert all(cal.determined.values())
    est = np.array([cal.robot.left_diameter, cal.robot.right_diameter, cal.robot.wheel_base])
    truth = np.array([TRUE.left_diameter, TRUE.right_diameter, TRUE.wheel_base])
    std = np.sqrt(np.diag(cal.cov))
    assert np.all(np.abs(est - truth) <= 4.5 * std)
    assert np.all(std < 1e-3 * truth)


def test_closed_loop_end_points_carry_no_scale() -> None:
    runs = [synthetic_run(s, closed=True) for s in range(3)]
    cal = calibrate_trajectory(runs, NOMINAL, window=None)
    assert not any(cal.determined.values())
    (d,) = cal.undetermined
    v = np.array(list(d.values()))
    np.testing.assert_allclose(np.abs(v), 1 / np.sqrt(3), atol=0.02)  # uniform scale
    whole = calibrate_trajectory(runs, NOMINAL)  # windows: the scale is determined
    assert all(whole.determined.values())


@pytest.mark.slow
def test_noise_fit_intervals_cover_the_truth_at_the_expected_rate() -> None:
    """40 synthetic data sets of 40 simulated runs each, k known: each interval should
    hold the truth 95 % of the time; 80 intervals, binomial mean 76, sd 1.95."""
    kl, kr = 0.003, 0.002
    moves = (np.array([3.0, 1.0]), np.array([1.0, 2.0]))
    nominal = dead_reckon(*moves, 0.4).pose
    hits = 0
    for i in range(40):
        r = simulate(*moves, 0.4, kl, kr, runs=40, partitions=50, seed=1000 + i, workers=1)
        g = group_from_runs(r.samples - nominal, [moves] * 40, 0.4)
        f = fit_noise([g])
        hits += (f.k_left_ci[0] <= kl <= f.k_left_ci[1]) + (
            f.k_right_ci[0] <= kr <= f.k_right_ci[1]
        )
    assert 70 <= hits <= 80


def test_noise_fit_needs_repeats() -> None:
    g = group_from_runs(np.zeros((1, 3)), [(np.ones(3), np.ones(3))], 0.4)
    with pytest.raises(OdokitInputError, match="needs repeated runs"):
        fit_noise([g])


def test_real_robot_study() -> None:
    """README figures: the bundled real runs (calibrate on squares, validate elsewhere)."""
    from odokit.studies.real_robot import run_study

    s = run_study()
    assert s.calibration_runs == 16 and s.heldout_runs == 46
    assert s.umbmark.emax_before == pytest.approx(0.1020, abs=5e-4)
    assert s.umbmark.emax_after == pytest.approx(0.0084, abs=5e-4)
    rms = s.heldout_rms
    assert rms["nominal"] == pytest.approx(0.0750, abs=5e-4)
    assert rms["umbmark"] == pytest.approx(0.0288, abs=5e-4)
    assert rms["trajectory"] == pytest.approx(0.0158, abs=5e-4)
    assert rms["trajectory"] < 0.6 * rms["umbmark"]  # trajectory calibration wins by 45 %
    assert s.noise.k_right_ci[0] < s.noise.k_right < s.noise.k_right_ci[1]

"""The error-model fit over the whole motion (``fit_error_model(..., every=S)``): windows.

Checks: which points are observed; derivation 3b of :mod:`odokit.calibration.error_fit._blocks`
(a residual clock offset moves the error at a moving point by ``-g_k tau_0``,
``g_k = Phi(t_k, 0) m_0 - v_k``) against a noise-free ground truth read late; derivation 12
of :mod:`odokit.calibration.error_fit._windows` (the windows' joint covariance) by Monte Carlo at a
large heading spread; and, on synthetic runs drawn from the model, that the windows carry
the information the end points lack (the issue: "end points carry little information"),
with intervals that cover the truth at heading spreads near 0.1 rad and above, where the
end-point fit's do not.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_error_fit import (
    DT,
    ROBOT,
    TRUTH,
    SyntheticRun,
    integrate_many,
    path,
    synthetic_runs,
    true_wheels,
)
from test_error_fit_coverage import COVERAGE_TRUTH, TERMS, Coverage, table

from input_helpers import cli, refused
from odokit.calibration.error_fit import _blocks as blocks
from odokit.calibration.error_fit import fit_error_model
from odokit.calibration.error_fit._windows import windowed
from odokit.core.kelly import Trajectory
from odokit.core.relative import relative_pose
from odokit.errors import OdokitInputError


def test_points_are_the_grid_the_standstill_midpoints_and_the_end() -> None:
    t = np.arange(101) * 0.1  # 10 s
    rest = [(30, 40)]  # poses 30..40 at rest: the midpoint 35 stands for them
    idx = blocks.observed_points(t, rest, 2.0)
    assert idx.tolist() == [20, 35, 60, 80, 100]  # 4.0 s (pose 40) is inside the rest
    assert blocks.observed_points(t, rest, None).tolist() == [35]
    assert blocks.observed_points(t, [], None).tolist() == [100]  # the fallback
    assert blocks.observed_points(t, [(90, 100)], 2.5).tolist() == [25, 50, 75, 95]


def _late_run(delay: float) -> tuple[SyntheticRun, np.ndarray]:
    """A noise-free run whose GT row at time t is the pose at time t + delay, relative to
    the pose at ``delay`` (the recordings' convention); its odometry poses."""
    dl, dr = path("mixed", stops=1)
    odo = Trajectory.from_wheels(dl, dr, ROBOT.wheel_base).poses
    t = np.arange(dl.size + 1) * DT
    late = np.stack([np.interp(t + delay, t, odo[:, c]) for c in range(3)], axis=-1)
    d = late - late[0]
    c, s = math.cos(late[0, 2]), math.sin(late[0, 2])
    gt = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=-1)
    ticks = dl / ROBOT.left_distance_per_tick, dr / ROBOT.right_distance_per_tick
    return SyntheticRun(t, gt, *ticks), odo


def test_a_late_ground_truth_moves_every_moving_point_by_its_velocity() -> None:
    """Derivation 3b: the error is ``x[:, 0] tau_0`` (the mean column, ``-g``) to first
    order in ``tau_0``, at the standstill and at every point along the motion where the
    velocity is smooth (the path's pieces join with a jump in velocity, which the central
    difference halves). The start term alone (``v_k`` left out) is off by the velocity: the
    check has power."""
    delay = 0.02  # s
    run, odo = _late_run(delay)
    b = blocks.build_block(run, ROBOT, every=1.0)
    assert b.idx.size > 10
    first_order = b.x[:, 0] * delay
    v = blocks.odometry_velocity(run.t, odo, b.idx)
    h = blocks.VELOCITY_HALF_WIDTH  # the wheels' increments change within the window:
    ticks = np.stack([run.ticks_left, run.ticks_right], axis=-1)
    kink = np.array([np.ptp(ticks[max(i - h, 0) : i + h], axis=0).max() > 0 for i in b.idx])
    assert 0 < kink.sum() < 3
    smooth = np.repeat(~kink, 3)
    assert np.max(np.abs(v[~kink])) * delay > 0.01  # the velocity term: 10 mm or mrad
    err = np.abs(b.y - first_order)[smooth]
    assert np.max(err) < 0.05 * np.max(np.abs(first_order))
    start_only = np.abs(b.y - (first_order - v.ravel() * delay))[smooth]
    assert np.max(start_only) > 10 * np.max(err)


def test_points_along_the_motion_narrow_the_intervals_around_the_truth() -> None:
    """24 synthetic runs (the coverage test's truth): the wheel constants' and the turn
    slip's 95 % intervals are at least 2.5 times narrower with a point every second than
    at the end points alone, and hold the truth (each misses by chance with probability
    5 %; the seed is fixed)."""
    runs = synthetic_runs(COVERAGE_TRUTH, 6, seed=5)
    ends = fit_error_model(runs, ROBOT, terms=TERMS, select=False)
    along = fit_error_model(runs, ROBOT, terms=TERMS, select=False, every=1.0)
    assert along.n_obs > 10 * ends.n_obs
    assert (along.every, ends.every) == (1.0, None) and along.as_dict()["every"] == 1.0
    assert [r["points"] for r in along.runs][:6] == [8] * 6  # the 1.5 m line: 7.5 s + end
    for k in ("k_left", "k_right", "turn_heading"):
        lo, hi = along.intervals[k]
        lo0, hi0 = ends.intervals[k]
        assert lo <= COVERAGE_TRUTH[k] <= hi, (k, lo, hi)
        assert (hi0 - lo0) > 2.5 * (hi - lo), (k, hi0 - lo0, hi - lo)


@pytest.mark.parametrize("every", [0.0, -1.0, math.nan, math.inf, "1", True])
def test_every_must_be_a_positive_number(every: object) -> None:
    runs = synthetic_runs(COVERAGE_TRUTH, 1, seed=1, kinds=("line",))
    with pytest.raises(OdokitInputError, match="`every`"):
        fit_error_model(runs, ROBOT, terms=TERMS, select=False, every=every)  # type: ignore[arg-type]


def test_windows_match_monte_carlo_where_world_frame_errors_are_biased() -> None:
    """Derivation 12: the windows' joint covariance ``T U T^T`` (all five robot sources)
    against 4000 exact-arc Monte Carlo runs of the mixed path, windows of 1 s, at the noise
    of ``TRUTH`` plus both distance slips (end heading sd 0.13 rad). Every element's z uses
    the normal-theory standard error of a sample covariance (~1000 distinct elements:
    |z| < 4.5 fails by chance with probability ~0.7 %). The mean is what separates windows
    from world-frame errors: the errors' mean vector, whitened by the model over its 45
    components, has chi2 / dof near 40 for the world-frame errors at the same points (the
    path's second-order shortening, which the end-point fit takes for noise), and 1.3-1.6 for
    the windows over seeds (a small second-order remainder inside the windows; chi2_45 / 45
    exceeds 2.0 with probability 1e-4)."""
    truth = {k: TRUTH[k] for k in ("k_left", "k_right", "turn_heading")}
    truth |= {"along": 2e-3, "turn_along": 4e-3}
    dl, dr = path("mixed", stops=1)
    odo = Trajectory.from_wheels(dl, dr, ROBOT.wheel_base).poses
    t = np.arange(dl.size + 1) * DT
    ticks = dl / ROBOT.left_distance_per_tick, dr / ROBOT.right_distance_per_tick
    run = SyntheticRun(t, odo, *ticks)
    world = blocks.build_block(run, ROBOT, every=1.0)
    win = windowed(world)
    idx, start = win.idx, np.r_[0, win.idx[:-1]]
    reps = 4000
    tl, tr = true_wheels(dl, dr, truth, reps, np.random.default_rng(3))
    true = integrate_many(tl, tr, ROBOT.wheel_base)
    assert 0.1 < np.std(true[:, -1, 2]) < 0.16
    r = relative_pose(true[:, start], true[:, idx]) - relative_pose(odo[start], odo[idx])
    e = (true[:, idx] - odo[idx]).reshape(reps, -1)
    chi2 = {}
    for name, sample, block in (("windows", r.reshape(reps, -1), win), ("world", e, world)):
        model = sum(truth[k] ** 2 * block.units[k] for k in truth)
        emp = np.cov(sample, rowvar=False)
        d2 = np.diag(emp)
        z = np.abs(emp - model) / np.sqrt((emp**2 + np.outer(d2, d2)) / (reps - 1))
        if name == "windows":
            assert np.max(z) < 4.5
        w = np.linalg.solve(np.linalg.cholesky(model), sample.mean(axis=0)) * math.sqrt(reps)
        chi2[name] = float(w @ w) / w.size
    assert chi2["windows"] < 2.0, chi2
    assert chi2["world"] > 10.0, chi2


# 50 sets: a 95 % coverage's binomial standard error is 3.1 %, so 95 % - 3 se = 85.8 %:
# at most 7 of the 50 intervals may miss (by chance >= 8 with probability 0.3 %)
N_SETS = 50
LOW = 0.95 - 3 * math.sqrt(0.95 * 0.05 / N_SETS)


@pytest.mark.slow
def test_window_intervals_cover_where_the_end_point_intervals_do_not() -> None:
    """50 seeded sets of 16 runs at the noise ``TRUTH`` (end heading sd 0.09-0.17 rad,
    where the end-point fit's wheel constants cover 84-93 %, tests/test_error_fit_coverage):
    with windows of 2 s every parameter's 95 % interval covers the truth in at least 85.8 %
    of the sets, and the mean variance estimate is within 3 standard errors of the truth."""
    est = {k: [] for k in TERMS}  # type: dict[str, list[float]]
    hit = {k: [] for k in TERMS}  # type: dict[str, list[bool]]
    for s in range(N_SETS):
        runs = synthetic_runs(TRUTH, 4, seed=20261221 + s)
        fit = fit_error_model(runs, ROBOT, terms=TERMS, select=False, every=2.0)
        for k in TERMS:
            lo, hi = fit.intervals[k]
            est[k].append(fit.parameters[k])
            hit[k].append(lo <= TRUTH[k] <= hi)
    rows = [Coverage(k, TRUTH[k], np.array(est[k]), np.array(hit[k])) for k in TERMS]
    print("\n" + table(rows))
    for row in rows:
        assert row.coverage >= LOW, (row.name, row.coverage)
        assert abs(row.z_mean(2)) < 3.0, (row.name, row.z_mean(2))


def test_cli_every_fits_the_windows_and_refuses_what_it_does_not_apply_to(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``calibrate noise --every 2`` on a bundled set of lines and turns gives the library's
    windowed fit of the same clock-aligned runs (over four times the end points' rows);
    ``--every`` elsewhere, or not positive, is refused with one line."""
    from odokit.calibration.clock import align_run, estimate_clock
    from odokit.io.optiodom import bundled_set_dirs, read_set
    from odokit.io.robot_file import read_robot

    robot = tmp_path / "robot.toml"
    robot.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\nticks_per_rev = 2796.8\n"
    )
    one = bundled_set_dirs("ivanjko")[0]  # 9 runs
    base = ["calibrate", "noise", "--optiodom", str(one), "--robot", str(robot), "--json"]
    status, out, err = cli(capsys, *base, "--every", "2", "--no-progress")
    assert status == 0, err
    res = json.loads(out)
    assert res["runs"] == 9 and res["every"] == 2.0
    ends = json.loads(cli(capsys, *base, "--no-progress")[1])
    assert res["n_obs"] > 4 * ends["n_obs"]  # runs of about 10 s: 4-5 windows each
    geometry = read_robot(robot).robot
    runs = list(read_set(one).runs)
    aligned = [align_run(r, estimate_clock(r, geometry)) for r in runs]
    fit = fit_error_model(aligned, geometry, every=2.0)
    assert res["k_left"] == pytest.approx(fit.parameters["k_left"], rel=1e-9)
    assert res["deviance"] == pytest.approx(fit.deviance, rel=1e-12)
    for args in (["--every", "2", "--fit", "repeats"], ["--every", "0"], ["--every", "-1"]):
        message = refused(capsys, *base, *args)
        assert "--every" in message
    assert "--every" in refused(
        capsys, "calibrate", "umbmark", "--bundled", "square", "--every", "2"
    )

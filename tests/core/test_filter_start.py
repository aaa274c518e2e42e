"""The filter's start (a fix at the start initialises it; the unknown start), the gate and
what is counted (issue 20 item 5, issue 21 items 8 and 15)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from input_helpers import cli, refused
from odokit import DiffDrive, WheelNoise, dead_reckon
from odokit.core.ekf import (
    UNKNOWN,
    Fix,
    LogFilter,
    PoseEKF,
    gate_limits,
    innovation_nis,
    run_with_fixes,
    unknown_cov,
)
from odokit.core.stats import nees
from references import relerr

ROBOT = DiffDrive(0.2, 0.084, 0.085, 2796.8)
NOISE = WheelNoise(1e-3, 2e-3)


def _log(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    tl = np.round(300 + 40 * rng.standard_normal(n)).astype(int)
    tr = np.round(320 + 40 * rng.standard_normal(n)).astype(int)
    return tl, tr, np.full(n, 0.05)


# ------------------------------------------------------------------ the start rule
def test_a_pose_fix_at_the_start_equals_starting_from_it() -> None:
    """A pose fix before the first sample, cov0 not given: the same run as starting at the
    fix with its covariance and no fix (the three filters)."""
    tl, tr, dt = _log(200)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    z, r = np.array([1.0, -2.0, 0.7]), np.diag([1e-4, 2e-4, 1e-3])
    fix = Fix(0.0, z, r)
    ref = run_with_fixes(dl, dr, dt, ROBOT, [], noise=NOISE, pose0=z, cov0=r)
    run = run_with_fixes(dl, dr, dt, ROBOT, [(0, fix)], noise=NOISE)
    assert run.counts.applied == 1
    assert np.abs(run.poses[1:] - ref.poses[1:]).max() < 1e-12
    assert relerr(run.covs[1:], ref.covs[1:]) < 1e-12
    # LogFilter: a fix at t_ref; PoseEKF: a fix before the first reading
    t = 0.05 * np.arange(1, 201)
    lf = LogFilter(ROBOT, NOISE, [fix], 0.0)
    out = lf.run(t, dl, dr)
    assert lf.counts.applied == 1 and lf.counts.outside == 0
    assert np.abs(out[0] - ref.poses[1:]).max() < 1e-12 and relerr(out[1], ref.covs[1:]) < 1e-12
    f = PoseEKF(ROBOT, NOISE)
    f.correct(fix)
    f.update(0.0, 0, 0)
    cl, cr = np.cumsum(tl), np.cumsum(tr)
    for i in range(200):
        f.update(t[i], int(cl[i]), int(cr[i]))
    assert np.abs(f.pose - ref.poses[-1]).max() < 1e-12 and relerr(f.cov, ref.covs[-1]) < 1e-12


def test_a_fix_at_the_end_of_the_first_sample_initialises_every_filter() -> None:
    """A fix at the first row's time (after its arc), cov0 not given: the start is unknown,
    so the fix sets the pose (it used to meet a zero covariance: zero gain, counted)."""
    tl, tr, dt = _log(50, 1)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    z, r = np.array([0.5, 0.2, 0.1]), np.diag([1e-4, 1e-4, 1e-3])
    run = run_with_fixes(dl, dr, dt, ROBOT, [(1, Fix(0.05, z, r))], noise=NOISE)
    ref = run_with_fixes(dl[1:], dr[1:], dt[1:], ROBOT, [], noise=NOISE, pose0=z, cov0=r)
    assert run.counts.applied == 1
    # after one sample from the unknown start: the position as the fix's, the heading
    # weighed against the pi^2 prior (a share R_tt / pi^2 = 1e-4 of the difference)
    assert np.abs(run.poses[2:] - ref.poses[1:]).max() < 1e-4 * 0.2
    assert relerr(run.covs[2:], ref.covs[1:]) < 2e-4
    # before the fix: the unknown start, predicted over one sample
    assert run.covs[1][0, 0] >= 1e30 and run.covs[1][2, 2] >= math.pi**2
    t = 0.05 * np.arange(1, 51)
    lf = LogFilter(ROBOT, NOISE, [Fix(0.05, z, r)], 0.0)
    out = lf.run(t, dl, dr)
    assert lf.applied == 1 and relerr(out[1][1:], run.covs[2:]) < 1e-12
    f = PoseEKF(ROBOT, NOISE)
    f.update(0.0, 0, 0)
    f.update(0.05, int(tl[0]), int(tr[0]))
    f.correct(Fix(0.05, z, r))
    assert f.counts.applied == 1
    assert np.abs(f.pose - z).max() < 2e-5 and relerr(f.cov, r) < 2e-4
    assert relerr(f.cov, out[1][0]) < 1e-12 and np.abs(f.pose - out[0][0]).max() < 1e-12
    # with the start given as known (cov0 zeros) the fix has no effect, and says so
    known = run_with_fixes(
        dl, dr, dt, ROBOT, [(0, Fix(0.0, z, r))], noise=NOISE, cov0=np.zeros((3, 3))
    )
    assert known.counts.applied == 0 and known.counts.no_effect == 1
    assert np.array_equal(known.poses[0], [0.0, 0.0, 0.0])


def test_a_position_start_leaves_the_heading_unknown_until_a_heading_fix() -> None:
    tl, tr, dt = _log(40, 2)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    r2 = np.diag([1e-4, 1e-4])
    pos = Fix(0.0, np.array([1.0, 2.0]), r2)
    pose = Fix(1.0, np.array([1.5, 2.1, 0.3]), np.diag([1e-4, 1e-4, 1e-3]))
    run = run_with_fixes(dl, dr, dt, ROBOT, [(0, pos), (20, pose)], noise=NOISE)
    # after the position fix: x, y from it, the heading variance pi^2 plus the process
    # noise of the samples since (that of dead reckoning from a known heading)
    dr0 = dead_reckon(dl[:19], dr[:19], ROBOT, noise=NOISE)
    assert run.covs[19][2, 2] == pytest.approx(math.pi**2 + dr0.cov[2, 2], rel=1e-12)
    assert run.poses[0][:2].tolist() == [0.0, 0.0]  # the prediction before the fix
    assert run.counts.applied == 2
    # the heading fix determines the heading: the posterior heading variance is the
    # fix's combined with the wide prior, ~1e-3 (not pi^2)
    after = run_with_fixes(dl[:20], dr[:20], dt[:20], ROBOT, [(0, pos), (20, pose)], noise=NOISE)
    # run_with_fixes reports the state before the fixes at a sample: take the one after
    # by a zero-length continuation
    cont = run_with_fixes(
        np.zeros(1), np.zeros(1), np.ones(1), ROBOT, [], noise=NOISE,
        pose0=after.poses[-1], cov0=after.covs[-1],
    )  # fmt: skip
    f = PoseEKF(ROBOT, NOISE)
    f.correct(Fix(0.0, pos.z, pos.cov))
    f.update(0.0, 0, 0)
    assert f.cov[2, 2] == math.pi**2 and relerr(f.cov[:2, :2], r2) < 1e-12
    cl, cr = np.cumsum(tl), np.cumsum(tr)
    for i in range(20):
        f.update(0.05 * (i + 1), int(cl[i]), int(cr[i]))
    assert relerr(f.cov, cont.covs[0]) < 1e-9
    f.correct(Fix(1.0, pose.z, pose.cov))
    assert f.cov[2, 2] < 1e-3 and abs(f.pose[2] - 0.3) < 0.05


def test_unknown_cov_and_the_cli_default() -> None:
    assert np.array_equal(unknown_cov(), np.diag([1e30, 1e30, math.pi**2]))
    with pytest.raises(ValueError, match="`cov0`"):
        PoseEKF(ROBOT, NOISE, cov0="diffuse")


# ------------------------------------------------------------------ Monte Carlo NEES
def _simulate(rng: np.random.Generator, n: int, k: WheelNoise) -> tuple[np.ndarray, ...]:
    """True wheel distances, the odometer's (eq. 4 noise), and the true poses."""
    d_true_l = 0.02 + 0.01 * rng.random(n)
    d_true_r = 0.02 + 0.01 * rng.random(n)
    ml = d_true_l + rng.standard_normal(n) * k.k_left * np.sqrt(d_true_l)
    mr = d_true_r + rng.standard_normal(n) * k.k_right * np.sqrt(d_true_r)
    from odokit.core.kinematics import integrate

    truth = integrate(d_true_l, d_true_r, ROBOT.wheel_base, np.array([1.0, -1.0, 0.4]))
    return ml, mr, truth


@pytest.mark.parametrize("start", ["unknown", "pose0 with cov0"])
def test_nees_is_chi_square_by_monte_carlo(start: str) -> None:
    """Simulated runs with the model's wheel noise, pose fixes from the truth with their
    own noise every 25 samples: the NEES of the prediction has mean 3 (within 3 standard
    errors, counting each run's mean as one sample), from the unknown start too."""
    rng = np.random.default_rng(20)
    k = WheelNoise(3e-3, 3e-3)
    r = np.diag([0.02**2, 0.02**2, 0.03**2])
    means = []
    for _ in range(300):
        ml, mr, truth = _simulate(rng, 100, k)
        fixes = [
            (j, Fix(0.05 * j, truth[j] + rng.multivariate_normal(np.zeros(3), r), r))
            for j in range(0, 100, 25)
        ]
        if start == "unknown":
            out = run_with_fixes(ml, mr, np.full(100, 0.05), ROBOT, fixes, noise=k, cov0=UNKNOWN)
        else:
            p0 = truth[0] + rng.multivariate_normal(np.zeros(3), r)
            out = run_with_fixes(
                ml, mr, np.full(100, 0.05), ROBOT, fixes[1:], noise=k, pose0=p0, cov0=r
            )
        assert out.counts.applied == len(fixes) - (start != "unknown")
        means.append(nees(truth[1:] - out.poses[1:], out.covs[1:]).mean())
    m = np.array(means)
    se = m.std(ddof=1) / np.sqrt(m.size)
    assert abs(m.mean() - 3.0) < 3 * se, (m.mean(), se)
    assert se < 0.15  # the test can tell a 15 % error in the covariance


# ------------------------------------------------------------------ the gate
def test_gate_limits_are_the_chi_square_quantiles() -> None:
    from scipy.stats import chi2

    lim = gate_limits(0.999)
    assert lim is not None
    assert lim[0] == pytest.approx(chi2.ppf(0.999, 2), rel=1e-12)
    assert lim[1] == pytest.approx(chi2.ppf(0.999, 3), rel=1e-12)
    assert gate_limits(None) is None
    for bad in (0.0, 1.0, -0.5, 2, True, "0.9", math.nan):
        with pytest.raises(ValueError, match="`gate`"):
            gate_limits(bad)


def test_the_gate_rejects_an_outlier_and_accepts_inliers() -> None:
    tl, tr, dt = _log(300, 3)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    r = np.diag([1e-4, 1e-4])
    clean = dead_reckon(dl, dr, ROBOT).poses
    rng = np.random.default_rng(4)
    fixes = [(j, Fix(0.05 * j, clean[j, :2] + rng.normal(0, 0.01, 2), r)) for j in (0, 100, 200)]
    outlier = (150, Fix(7.5, clean[150, :2] + [1.0, -1.0], r))
    run = run_with_fixes(dl, dr, dt, ROBOT, [*fixes, outlier], noise=NOISE, gate=0.999)
    assert (run.counts.applied, run.counts.rejected, run.counts.no_effect) == (3, 1, 0)
    ref = run_with_fixes(dl, dr, dt, ROBOT, fixes, noise=NOISE)  # as if it were not there
    # (to rounding: the prediction is split at the rejected fix's sample)
    assert (
        np.abs(run.poses - ref.poses).max() < 1e-12 and relerr(run.covs[1:], ref.covs[1:]) < 1e-12
    )
    ungated = run_with_fixes(dl, dr, dt, ROBOT, [*fixes, outlier], noise=NOISE)
    assert ungated.counts.applied == 4
    # the NIS of the outlier, beyond the gate; of an inlier, inside
    x, p = tuple(ref.poses[150]), tuple(ref.covs[150][np.triu_indices(3)])
    assert innovation_nis(x, p, outlier[1]) > 1e3  # type: ignore[arg-type]


def test_pose_ekf_and_log_filter_count_what_became_of_each_fix() -> None:
    tl, tr, _ = _log(100, 5)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    clean = dead_reckon(dl, dr, ROBOT).poses
    r = np.diag([1e-4, 1e-4])
    fixes = [
        Fix(-1.0, np.zeros(2), r),  # before the log: outside
        Fix(0.0, clean[0, :2], r),  # the start: applied
        Fix(2.0, clean[40, :2] + 5.0, r),  # an outlier: rejected
        Fix(3.0, clean[60, :2], np.eye(2) * 1e308),  # no information: no effect
        Fix(4.0, clean[80, :2], r),  # applied
        Fix(9.0, np.zeros(2), r),  # after the log: outside
    ]
    t = 0.05 * np.arange(1, 101)
    lf = LogFilter(ROBOT, NOISE, fixes, 0.0, gate=0.999)
    lf.run(t[:50], dl[:50], dr[:50])
    lf.run(t[50:], dl[50:], dr[50:])
    c = lf.counts.as_dict()
    assert c == {"fixes_applied": 2, "fixes_rejected": 1, "fixes_no_effect": 1, "fixes_outside": 2}
    f = PoseEKF(ROBOT, NOISE, gate=0.999)
    f.correct(fixes[1])
    f.update(0.0, 0, 0)
    cl, cr = np.cumsum(tl), np.cumsum(tr)
    for i in range(100):
        f.update(t[i], int(cl[i]), int(cr[i]))
        for fx in fixes[2:5]:
            if abs(fx.t - t[i]) < 1e-9:
                before = (f.pose, f.cov)
                f.correct(fx)
                if fx is not fixes[4]:
                    assert np.array_equal(f.pose, before[0]) and np.array_equal(f.cov, before[1])
    assert (f.counts.applied, f.counts.rejected, f.counts.no_effect) == (2, 1, 1)


# ------------------------------------------------------------------ the command line
def _files(tmp_path: Path, outlier: bool = False) -> tuple[Path, Path, Path]:
    from odokit.io.robot_file import write_robot

    tl, tr, _ = _log(200, 6)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    truth = dead_reckon(dl, dr, ROBOT).poses  # the pose after each row (row 0 from 0)
    log = tmp_path / "log.csv"
    with log.open("w") as fh:
        fh.write("t,ticks_left,ticks_right,gt_x,gt_y,gt_theta\n")
        for i in range(200):
            g = truth[i + 1]
            fh.write(f"{0.05 * i},{tl[i]},{tr[i]},{g[0]},{g[1]},{g[2]}\n")
    fixes = tmp_path / "fixes.csv"
    with fixes.open("w") as fh:
        fh.write("t,x,y,theta,var_x,var_y,var_theta\n")
        for i in range(0, 200, 40):
            g = truth[i + 1]
            fh.write(f"{0.05 * i},{g[0]},{g[1]},{g[2]},1e-4,1e-4,1e-3\n")
        if outlier:
            g = truth[101]
            fh.write(f"{0.05 * 100},{g[0] + 3},{g[1]},,1e-4,1e-4,\n")
    robot = write_robot(tmp_path / "r.toml", ROBOT, NOISE)
    return log, fixes, robot


def test_cli_start_gate_and_counts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log, fixes, robot = _files(tmp_path, outlier=True)
    base = ["filter", str(log), "--robot", str(robot), "--fixes", str(fixes), "--json"]
    code, out, err = cli(capsys, *base, "-o", str(tmp_path / "a.csv"))
    assert code == 0, err
    d = json.loads(out)
    # the first fix (t = 0, the first row) initialises the unknown start
    assert (d["fixes_applied"], d["fixes_rejected"], d["fixes_outside"]) == (5, 1, 0)
    assert d["nees_samples"] == 199  # the first row's prediction: the unknown start
    a = np.loadtxt(tmp_path / "a.csv", delimiter=",", skiprows=1)
    assert (
        abs(a[0, 1:4] - np.loadtxt(fixes, delimiter=",", skiprows=1, max_rows=1)[1:4]).max() < 1e-12
    )
    code, out, _ = cli(capsys, *base, "-o", str(tmp_path / "b.csv"), "--gate", "none")
    assert code == 0 and json.loads(out)["fixes_applied"] == 6
    # a known start: the fix at t = 0 (after the first row's arc) meets the covariance of
    # that arc alone, and the start is not moved to the fix
    code, out, _ = cli(capsys, *base, "-o", str(tmp_path / "c.csv"), "--cov0-diag", "0,0,0")
    d = json.loads(out)
    assert code == 0 and (d["fixes_applied"], d["fixes_no_effect"]) == (5, 0)
    assert d["nees_samples"] == 200
    code, out, _ = cli(
        capsys, "filter", str(log), "--robot", str(robot), "--fixes", str(fixes),
        "-o", str(tmp_path / "d.csv"), "--pose0", "0,0,0", "--cov0", "1e-4,0,0,0,1e-4,0,0,0,1e-3",
    )  # fmt: skip
    assert code == 0 and "5 fixes applied, 1 rejected by the gate" in out


@pytest.mark.parametrize(
    ("flag", "value", "match"),
    [
        ("--gate", "1", "--gate"),
        ("--gate", "0", "--gate"),
        ("--gate", "nan", "--gate"),
        ("--gate", "abc", "--gate"),
        ("--pose0", "1,2", "--pose0"),
        ("--pose0", "1,2,inf", "--pose0"),
        ("--cov0", "1,2,3", "--cov0"),
        ("--cov0", "1,2,3,4,5,6,7,8,9", "`cov0` to be symmetric"),
        ("--cov0-diag", "-1,1,1", "`cov0` to be positive semi-definite"),
        ("--cov0-diag", "1,1,nan", "--cov0-diag"),
    ],
)
def test_cli_bad_start_and_gate_values(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], flag: str, value: str, match: str
) -> None:
    log, fixes, robot = _files(tmp_path)
    line = refused(
        capsys, "filter", str(log), "--robot", str(robot), "--fixes", str(fixes),
        "-o", str(tmp_path / "o.csv"), flag, value,
    )  # fmt: skip
    assert match in line
    assert not (tmp_path / "o.csv").exists()

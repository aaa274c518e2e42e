"""Online estimator, EKF and the consistency study on the real robot."""

from __future__ import annotations

import json
from concurrent.futures import Future
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest

from odokit import DiffDrive, OdokitInputError, WheelNoise, dead_reckon
from odokit.cli import main
from odokit.core.ekf import Fix, PoseEKF, run_with_fixes
from odokit.core.kelly import Quantization, Trajectory, propagate
from odokit.core.online import OdometryEstimator
from references import relerr

if TYPE_CHECKING:
    from odokit.studies.consistency import ConsistencyResult

ROBOT = DiffDrive(0.2, 0.084, 0.085, 2796.8)
NOISE = WheelNoise(1e-3, 2e-3)


def ticks(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (
        np.round(30 + 20 * rng.standard_normal(n)).astype(int),
        np.round(32 + 20 * rng.standard_normal(n)).astype(int),
    )


@pytest.mark.parametrize(("bits", "signed"), [(16, False), (16, True), (32, True), (None, False)])
def test_estimator_equals_dead_reckon_through_wraps(bits: int | None, signed: bool) -> None:
    tl, tr = ticks(5000)
    est = OdometryEstimator(ROBOT, NOISE, counter_bits=bits)
    c0 = np.array([65_500, -32_700]) if bits == 16 else np.array([2**31 - 100, -(2**31) + 50])
    cl = c0[0] + np.concatenate(([0], np.cumsum(tl)))
    cr = c0[1] + np.concatenate(([0], np.cumsum(tr)))
    if bits is not None:
        m = 2**bits
        cl, cr = cl % m, cr % m
        if signed:
            cl = np.where(cl >= m // 2, cl - m, cl)
            cr = np.where(cr >= m // 2, cr - m, cr)
    for i in range(cl.size):
        est.update(0.05 * i, int(cl[i]), int(cr[i]))
    dl, dr = ROBOT.wheel_distances(tl, tr)
    ref = dead_reckon(dl, dr, ROBOT.wheel_base, NOISE.k_left, NOISE.k_right, engine="numpy")
    assert np.abs(est.pose - ref.pose).max() < 1e-12 * np.abs(ref.pose).max()
    assert relerr(est.cov, ref.cov) < 1e-12


def test_rejections_leave_the_state_unchanged() -> None:
    est = OdometryEstimator(ROBOT, NOISE, counter_bits=16, max_step=1000)
    est.update(0.0, 0, 0)
    est.update(0.1, 100, 120)
    pose, cov = est.pose, est.cov
    for args, match in [
        ((0.1, 150, 150), "does not increase"),
        ((0.05, 150, 150), "does not increase"),
        ((0.2, 100 + 32768, 120), "half the 16-bit range"),
        ((0.2, 5000, 120), "more than max_step"),
        ((0.2, 70000, 120), "outside a 16-bit counter's range"),
        ((0.2, 1.5, 120), "integer count"),
        ((float("nan"), 1, 1), "finite"),
    ]:
        with pytest.raises(OdokitInputError, match=match):
            est.update(*args)
        assert np.array_equal(est.pose, pose) and np.array_equal(est.cov, cov)
    est.update(0.2, 150, 170)  # and it goes on
    assert est.pose[0] > pose[0]


def test_reset() -> None:
    est = OdometryEstimator(ROBOT, NOISE)
    est.update(0.0, 0, 0)
    est.update(0.1, 1000, 1000)
    est.reset((1.0, 2.0, 0.5), np.eye(3) * 1e-4)
    assert est.pose.tolist() == [1.0, 2.0, 0.5] and np.array_equal(est.cov, np.eye(3) * 1e-4)
    est.update(0.2, 2000, 2000)
    assert est.pose[0] > 1.0


def test_quantization_matches_the_kelly_source() -> None:
    tl, tr = ticks(300, 4)
    est = OdometryEstimator(ROBOT, NOISE, quantization=True)
    cl, cr = np.concatenate(([0], np.cumsum(tl))), np.concatenate(([0], np.cumsum(tr)))
    for i in range(cl.size):
        est.update(0.05 * i, int(cl[i]), int(cr[i]))
    dl, dr = ROBOT.wheel_distances(tl, tr)
    t = Trajectory.from_wheels(dl, dr, ROBOT.wheel_base)
    model = WheelNoise(NOISE.k_left, NOISE.k_right) + Quantization(
        ROBOT.left_distance_per_tick, ROBOT.right_distance_per_tick
    )
    assert relerr(est.cov, propagate(t, model).cov) < 1e-12


def test_twist_covariance() -> None:
    est = OdometryEstimator(ROBOT, NOISE)
    est.update(0.0, 0, 0)
    est.update(0.05, 300, 330)
    dl, dr = 300 * ROBOT.left_distance_per_tick, 330 * ROBOT.right_distance_per_tick
    v, w = est.twist
    assert v == pytest.approx((dl + dr) / 2 / 0.05) and w == pytest.approx((dr - dl) / 0.2 / 0.05)
    ql, qr = 1e-6 * dl, 4e-6 * dr
    c = est.twist_cov
    assert c[0, 0] == pytest.approx((ql + qr) / 4 / 0.05**2, rel=1e-12)
    assert c[1, 1] == pytest.approx((ql + qr) / 0.2**2 / 0.05**2, rel=1e-12)
    assert c[0, 1] == pytest.approx((qr - ql) / (2 * 0.2) / 0.05**2, rel=1e-12)
    ros = est.twist_cov_ros()
    assert ros.shape == (6, 6) and ros[0, 0] == c[0, 0] and ros[5, 5] == c[1, 1]


def test_twist_covariance_by_monte_carlo() -> None:
    rng = np.random.default_rng(1)
    dl, dr, dt = 0.02, 0.025, 0.05
    el = rng.normal(0, np.sqrt(1e-6 * dl), 200_000)
    er = rng.normal(0, np.sqrt(4e-6 * dr), 200_000)
    v = ((dl + el) + (dr + er)) / 2 / dt
    w = ((dr + er) - (dl + el)) / 0.2 / dt
    est = OdometryEstimator(ROBOT, NOISE)
    est.update_distances(dt, dl, dr)
    s = np.cov(np.stack((v, w)))
    d = np.diag(est.twist_cov)
    se = np.sqrt((est.twist_cov**2 + np.outer(d, d)) / (v.size - 1))
    assert np.all(np.abs(s - est.twist_cov) <= 4.5 * se)


def test_ekf_fixes_and_their_checks() -> None:
    f = PoseEKF(ROBOT, NOISE)
    f.update(0.0, 0, 0)
    f.update(1.0, 20000, 20000)
    p_before, x_before = f.cov, f.pose
    z = x_before[:2] + np.array([0.01, -0.005])
    f.correct(Fix(1.0, z, np.eye(2) * 1e-6))
    # the posterior lies between prediction and fix, by the ratio of the variances
    gain = p_before[0, 0] / (p_before[0, 0] + 1e-6)
    assert f.cov[0, 0] < p_before[0, 0]
    assert f.pose[0] == pytest.approx(x_before[0] + 0.01 * gain, rel=0.2)
    f.correct(Fix(1.0, np.append(z, x_before[2]), np.eye(3) * 1e-6))
    assert np.linalg.eigvalsh(f.cov).min() > 0
    state = (f.pose, f.cov)
    with pytest.raises(OdokitInputError, match="older than the filter's state"):
        f.correct(Fix(0.5, np.zeros(2), np.eye(2)))
    with pytest.raises(OdokitInputError, match="positive definite"):
        Fix(1.0, np.zeros(2), np.diag([1e-4, 0.0]))
    with pytest.raises(OdokitInputError, match="symmetric"):
        Fix(1.0, np.zeros(2), np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(OdokitInputError, match="shape"):
        Fix(1.0, np.zeros(4), np.eye(4))
    assert np.array_equal(f.pose, state[0]) and np.array_equal(f.cov, state[1])


def test_batch_filter_equals_online_filter() -> None:
    tl, tr = ticks(400, 2)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    fixes = [
        (100, Fix(5.0, np.array([0.1, 0.2]), np.eye(2) * 1e-4)),
        (250, Fix(12.5, np.array([0.3, 0.1, 0.2]), np.eye(3) * 1e-4)),
    ]
    _, covs = run_with_fixes(dl, dr, np.full(400, 0.05), ROBOT, fixes, noise=NOISE)
    f = PoseEKF(ROBOT, NOISE)
    cl, cr = np.concatenate(([0], np.cumsum(tl))), np.concatenate(([0], np.cumsum(tr)))
    f.update(0.0, 0, 0)
    fx = dict(fixes)
    for i in range(1, 401):
        f.update(0.05 * i, int(cl[i]), int(cr[i]))
        assert relerr(f.cov, covs[i]) < 1e-10
        if i in fx:
            f.correct(fx[i])


def test_batch_filter_applies_every_fix_at_one_sample_once_in_order() -> None:
    """Two fixes after the same sample (and one after the last) are each applied once."""
    tl, tr = ticks(200, 3)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    a = Fix(5.0, np.array([0.1, 0.2]), np.eye(2) * 1e-4)
    b = Fix(5.0, np.array([0.12, 0.18, 0.05]), np.eye(3) * 4e-4)
    c = Fix(10.0, np.array([0.2, 0.1]), np.eye(2) * 1e-4)
    run = run_with_fixes(
        dl, dr, np.full(200, 0.05), ROBOT, [(100, a), (200, c), (100, b)], noise=NOISE
    )
    f = PoseEKF(ROBOT, NOISE)
    cl, cr = np.concatenate(([0], np.cumsum(tl))), np.concatenate(([0], np.cumsum(tr)))
    f.update(0.0, 0, 0)
    for i in range(1, 201):
        f.update(0.05 * i, int(cl[i]), int(cr[i]))
        assert relerr(f.cov, run.covs[i]) < 1e-10
        assert np.abs(f.pose - run.poses[i]).max() < 1e-12
        for k, fix in ((100, a), (100, b), (200, c)):
            if i == k:
                f.correct(fix)
    with pytest.raises(OdokitInputError, match="sample index"):
        run_with_fixes(dl, dr, np.full(200, 0.05), ROBOT, [(201, a)], noise=NOISE)


def test_filter_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from odokit.io.optiodom import bundled_set_dirs, read_set
    from odokit.io.robot_file import write_robot

    run = read_set(bundled_set_dirs("circular")[0]).runs[0]
    log = tmp_path / "log.csv"
    with log.open("w") as fh:
        fh.write("t,ticks_left,ticks_right,gt_x,gt_y,gt_theta\n")
        for i in range(run.t.size):
            tl = run.ticks_left[i - 1] if i else 0
            tr = run.ticks_right[i - 1] if i else 0
            fh.write(f"{run.t[i]},{tl:.0f},{tr:.0f},{run.gt[i, 0]},{run.gt[i, 1]},{run.gt[i, 2]}\n")
    fixes = tmp_path / "fixes.csv"
    with fixes.open("w") as fh:
        fh.write("t,x,y,theta,var_x,var_y,var_theta\n")
        for k in range(100, run.t.size, 100):
            fh.write(f"{run.t[k]},{run.gt[k, 0]},{run.gt[k, 1]},,1e-4,1e-4,\n")
    robot = write_robot(tmp_path / "r.toml", ROBOT, WheelNoise(1e-3, 2e-3))
    out = tmp_path / "f.csv"
    assert (
        main(
            [
                "filter",
                str(log),
                "--robot",
                str(robot),
                "--fixes",
                str(fixes),
                "-o",
                str(out),
                "--json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["fixes_applied"] == len(range(100, run.t.size, 100))
    assert 0 < d["nees_mean"] and 0 <= d["inside_95"] <= 1
    assert np.loadtxt(out, delimiter=",", skiprows=1).shape == (run.t.size, 10)


def test_consistency_on_the_real_robot(early: dict[str, Future[list[ConsistencyResult]]]) -> None:
    """The figures of the issue note: fixes every 5 s (pose, 1 cm / 0.02 rad)."""
    # measure(fix_every=5.0) of odokit.studies.consistency, started with the session
    # (conftest.py)
    ours, const = early["consistency"].result()
    assert ours.samples == const.samples == 45_360
    assert ours.nees_mean == pytest.approx(2.958, abs=0.01)
    assert ours.inside_95 == pytest.approx(0.937, abs=0.002)
    assert const.nees_mean == pytest.approx(2.910, abs=0.01)

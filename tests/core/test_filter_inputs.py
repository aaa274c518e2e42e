"""Bad input to the filter and the estimator: one OdokitInputError naming the argument,
never a TypeError, IndexError, LinAlgError, ZeroDivisionError or NaN (issue 21 items 8,
9, 15 and 21)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from input_helpers import refused
from odokit import DiffDrive, OdokitInputError, WheelNoise
from odokit.core.ekf import Fix, LogFilter, PoseEKF, run_with_fixes
from odokit.core.online import OdometryEstimator

ROBOT = DiffDrive(0.2, 0.084, 0.085, 2796.8)
NOISE = WheelNoise(1e-3, 2e-3)
DL = np.full(10, 0.01)
DT = np.full(10, 0.05)
FIX = Fix(0.0, np.zeros(2), np.eye(2) * 1e-4)


# ------------------------------------------------------------------ item 8: process noise
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"constant_q": (-1, -1)}, "`constant_q`"),
        ({"constant_q": (math.nan, 1e-3)}, "`constant_q`"),
        ({"constant_q": (1e-3,)}, "`constant_q`"),
        ({"constant_q": "ab"}, "`constant_q`"),
        ({"constant_q": (1e-3, 1e-3), "dt": -DT}, "`dt`"),
        ({"constant_q": (1e-3, 1e-3), "dt": np.full(10, math.nan)}, "`dt`"),
        ({"noise": NOISE, "dt": np.full(9, 0.05)}, "`dt`"),
        ({"noise": NOISE, "dt": 0.05}, "`dt`"),
        ({"noise": NOISE, "gate": 1.5}, "`gate`"),
        ({"noise": NOISE, "cov0": "diffuse"}, "`cov0`"),
        ({"noise": NOISE, "cov0": -np.eye(3)}, "`cov0`"),
        ({}, "`noise` and `constant_q`"),
    ],
)
def test_run_with_fixes_refuses_bad_noise_and_steps(kwargs: dict, match: str) -> None:  # type: ignore[type-arg]
    dt = kwargs.pop("dt", DT)
    with pytest.raises(OdokitInputError, match=match):
        run_with_fixes(DL, DL, dt, ROBOT, [], **kwargs)


def test_constant_q_is_used_when_valid() -> None:
    run = run_with_fixes(DL, DL, DT, ROBOT, [], constant_q=(1e-4, 1e-5))
    assert run.covs[-1][2, 2] == pytest.approx(1e-5 * 0.5, rel=1e-12)


# ------------------------------------------------------------------ item 21: the fixes
@pytest.mark.parametrize(
    ("fixes", "match"),
    [
        ([(2.0, FIX)], "sample index `k`"),
        ([(True, FIX)], "sample index `k`"),
        ([(np.array(2), FIX)], "sample index `k`"),
        ([[1, 2, 3]], "sequence of \\(k, Fix\\) pairs"),
        ([FIX], "sequence of \\(k, Fix\\) pairs"),
        (FIX, "sequence of \\(k, Fix\\) pairs"),
        ((2, FIX), "sequence of \\(k, Fix\\) pairs"),
        (np.array(3), "sequence of \\(k, Fix\\) pairs"),
        (5, "sequence of \\(k, Fix\\) pairs"),
        ([(2, (0.0, np.zeros(2), np.eye(2)))], "pair each index with a Fix"),
        ([(2, [1.0, 2.0])], "pair each index with a Fix"),
        ([(11, FIX)], "sample index in \\[0, 10\\]"),
        ([(-1, FIX)], "sample index in \\[0, 10\\]"),
    ],
)
def test_run_with_fixes_refuses_bad_fixes(fixes: object, match: str) -> None:
    with pytest.raises(OdokitInputError, match=match):
        run_with_fixes(DL, DL, DT, ROBOT, fixes, noise=NOISE)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((None, DL, DT, ROBOT), "`d_left`"),
        ((DL, DL[:5], DT, ROBOT), "same length"),
        ((DL, DL, DT, None), "`robot` to be a DiffDrive"),
        ((DL, DL, DT, 0.2), "`robot` to be a DiffDrive"),
    ],
)
def test_run_with_fixes_refuses_bad_logs_and_robots(args: tuple, match: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(OdokitInputError, match=match):
        run_with_fixes(*args, [], noise=NOISE)


def test_numpy_integer_indices_are_accepted() -> None:
    run = run_with_fixes(DL, DL, DT, ROBOT, [(np.int64(0), FIX)], noise=NOISE)
    assert run.counts.applied == 1


# ------------------------------------------------------------------ item 15: extreme fixes
@pytest.mark.parametrize(
    "cov",
    [np.eye(3) * 1e308, np.diag([1e-4, 1e-4, 1e308]), np.eye(3) * 1.7e308],
)
def test_a_fix_of_huge_variance_is_valid_and_has_no_effect(cov: np.ndarray) -> None:
    """Variances near the float64 limit: a valid fix (no LinAlgError), no information: the
    update changes nothing it cannot (and counts as no effect when it changes nothing)."""
    fix = Fix(0.5, np.array([0.3, 0.1, 0.2]), cov)
    assert np.array_equal(fix.cov, cov)
    known = run_with_fixes(
        DL, DL, DT, ROBOT, [(0, Fix(0.0, np.zeros(3), np.eye(3) * 1e-4))], noise=NOISE
    )
    run = run_with_fixes(
        DL, DL, DT, ROBOT, [(0, Fix(0.0, np.zeros(3), np.eye(3) * 1e-4)), (10, fix)], noise=NOISE
    )
    assert np.all(np.isfinite(run.covs))
    if cov[0, 0] > 1:  # nothing measured: the state unchanged, counted so
        assert (run.counts.applied, run.counts.no_effect) == (1, 1)
    np.testing.assert_array_equal(run.poses, known.poses)
    f = PoseEKF(ROBOT, NOISE, cov0=np.eye(3) * 1e-4)
    f.update(0.0, 0, 0)
    f.update(0.5, 100, 100)
    before = (f.pose, f.cov)
    f.correct(fix)
    if cov[0, 0] > 1:
        assert np.array_equal(f.pose, before[0]) and np.array_equal(f.cov, before[1])
        assert f.counts.no_effect == 1


@pytest.mark.parametrize("var", [1e-160, 1e-200, 1e-300])
@pytest.mark.parametrize("cov0", [None, "zeros", "unknown"])
def test_a_fix_of_tiny_variance_at_the_start(var: float, cov0: str | None) -> None:
    """Variances <= 1e-160 at t = 0 used to give ZeroDivisionError (the determinant of
    S underflows): now the pose is set to the fix (or, from a known start, unchanged)."""
    start = np.zeros((3, 3)) if cov0 == "zeros" else cov0
    z = np.array([0.1, -0.2, 0.3])
    run = run_with_fixes(
        DL, DL, DT, ROBOT, [(0, Fix(0.0, z, np.eye(3) * var))], noise=NOISE, cov0=start
    )
    assert np.all(np.isfinite(run.poses)) and np.all(np.isfinite(run.covs))
    if cov0 == "zeros":
        assert run.counts.no_effect == 1 and np.array_equal(run.poses[0], np.zeros(3))
    else:
        assert run.counts.applied == 1 and np.abs(run.poses[1] - z).max() < 0.011
    lf = LogFilter(ROBOT, NOISE, [Fix(0.0, z, np.eye(3) * var)], 0.0, cov0=start)
    out = lf.run(0.05 * np.arange(1, 11), DL, DL)
    assert np.all(np.isfinite(out[1]))


@pytest.mark.parametrize(
    ("t", "z", "cov", "match"),
    [
        (10**400, np.zeros(3), np.eye(3), "fix time `t`"),
        (math.inf, np.zeros(3), np.eye(3), "fix time `t`"),
        ("0", np.zeros(3), np.eye(3), "fix time `t`"),
        (0.0, np.zeros(3), -np.eye(3), "positive definite"),
        (0.0, np.zeros(3), np.diag([1.0, 1.0, 0.0]), "positive definite"),
        (0.0, np.zeros(3), np.full((3, 3), 1.7e308), "positive definite"),
        (0.0, np.zeros(3), np.diag([1.0, 1.0, math.inf]), "`fix cov` to be finite"),
        (0.0, [1e309, 0, 0], np.eye(3), "`fix z` to be finite"),
        (0.0, np.zeros(2), np.eye(3), "shape"),
    ],
)
def test_bad_fixes_name_the_argument(t: object, z: object, cov: object, match: str) -> None:
    with pytest.raises(OdokitInputError, match=match):
        Fix(t, z, cov)  # type: ignore[arg-type]


# ------------------------------------------------------------------ item 21: the estimator
def test_estimator_refuses_what_it_cannot_use_and_keeps_its_state() -> None:
    with pytest.raises(OdokitInputError, match="`robot` to be a DiffDrive"):
        OdometryEstimator(None, NOISE)  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="`robot` to be a DiffDrive"):
        PoseEKF(None, NOISE)  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="`robot` to be a DiffDrive"):
        LogFilter(None, NOISE, [], 0.0)  # type: ignore[arg-type]
    est = OdometryEstimator(ROBOT, NOISE)
    est.update(0.0, 0, 0)
    with pytest.raises(OdokitInputError, match="`t`"):
        est.update(5e-324, 10, 10)  # a twist of 1e321 m/s: refused, not ZeroDivisionError
    assert np.array_equal(est.pose, np.zeros(3)) and np.array_equal(est.twist, np.zeros(2))
    est.update(5e-324, 0, 0)  # no motion in 5e-324 s: a twist of zero, fine
    assert np.array_equal(est.twist_cov, np.zeros((2, 2)))
    for args, name in [
        (("0.1", 0.01, 0.01), "`dt`"),
        ((0.1, "0.01", 0.01), "`d_left`"),
        ((0.1, 0.01, None), "`d_right`"),
        ((True, 0.01, 0.01), "`dt`"),
        ((0.0, 0.01, 0.01), "`dt`"),
    ]:
        with pytest.raises(OdokitInputError, match=name):
            est.update_distances(*args)  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="`fix` to be a Fix"):
        PoseEKF(ROBOT, NOISE).correct((0.0, np.zeros(2), np.eye(2)))  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((FIX, 0.0), "`fixes` to be a sequence of Fix"),
        (([(0, FIX)], 0.0), "`fixes` to hold Fix objects"),
        (([], math.nan), "`t_ref`"),
        (([], "0"), "`t_ref`"),
    ],
)
def test_log_filter_refuses_bad_fixes_and_times(args: tuple, match: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(OdokitInputError, match=match):
        LogFilter(ROBOT, NOISE, *args)


def test_log_filter_refuses_bad_chunks() -> None:
    lf = LogFilter(ROBOT, NOISE, [], 0.0)
    t = 0.05 * np.arange(1, 11)
    for args, match in [
        ((t, DL[:5], DL[:5]), "one length"),
        ((t[::-1], DL, DL), "`t` to increase"),
        ((t - 1.0, DL, DL), "`t` to increase"),
        ((t, np.full(10, math.nan), DL), "`d_left`"),
        ((np.zeros(0), np.zeros(0), np.zeros(0)), "one length >= 1"),
    ]:
        with pytest.raises(OdokitInputError, match=match):
            lf.run(*args)


# ------------------------------------------------------------------ item 9: the NEES
def test_cli_nees_never_prints_infinity(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from odokit.io.robot_file import write_robot

    robot = write_robot(tmp_path / "r.toml", ROBOT, NOISE)
    fixes = tmp_path / "fixes.csv"
    fixes.write_text("t,x,y,theta,var_x,var_y,var_theta\n0.0,0,0,0,1e-4,1e-4,1e-3\n")
    for g in ("1e160", "1e300"):
        log = tmp_path / f"log{g}.csv"
        log.write_text(
            "t,ticks_left,ticks_right,gt_x,gt_y,gt_theta\n"
            + "".join(f"{0.05 * i},10,10,{g},0,0\n" for i in range(5))
        )
        line = refused(
            capsys, "filter", str(log), "--robot", str(robot), "--fixes", str(fixes),
            "-o", str(tmp_path / "o.csv"), "--json",
        )  # fmt: skip
        assert "`gt_x`, `gt_y`, `gt_theta` to give a finite NEES" in line
        assert not (tmp_path / "o.csv").exists()
    # 1e150: large but finite, printed as a number
    log = tmp_path / "log150.csv"
    log.write_text(
        "t,ticks_left,ticks_right,gt_x,gt_y,gt_theta\n"
        + "".join(f"{0.05 * i},10,10,1e150,0,0\n" for i in range(5))
    )
    from odokit.cli import main

    assert main(["filter", str(log), "--robot", str(robot), "--fixes", str(fixes),
                 "-o", str(tmp_path / "o.csv"), "--json"]) == 0  # fmt: skip
    d = json.loads(capsys.readouterr().out)
    assert math.isfinite(d["nees_mean"]) and d["nees_mean"] > 1e290

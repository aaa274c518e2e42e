"""Regression tests of issue 13 (reliability): numerics, the filter and the API checks.

One test (or one parametrized family) per cause, each named after it (cause 5, overflow
and the heading bound: test_overflow.py):

6. exact moments far from the origin and for tiny noise (central moments);
8. the filter: fixes between samples, `Fix` validation, the CLI's first row, the NEES;
10. wrong results accepted by design (UMBmark on circles, one Monte Carlo run, noise CSV);
11. API checks (bools, strings, numpy scalars, calibration inputs, the estimator);
12. the EKF never refuses a covariance it produced.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import mpmath as mp
import numpy as np
import pytest

from input_helpers import assert_one_error_line, cli
from odokit import OdokitInputError, dead_reckon
from odokit.calibration.noise import fit_noise, group_from_runs
from odokit.calibration.runs import GROUND_TRUTH_SIGMA
from odokit.calibration.trajectory import calibrate_trajectory
from odokit.calibration.umbmark import umbmark, umbmark_from_errors
from odokit.core.checks import as_cov, is_psd
from odokit.core.ekf import Fix, PoseEKF, run_with_fixes
from odokit.core.error_model import WheelNoise
from odokit.core.exact import exact_moments
from odokit.core.kinematics import integrate
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.io.optiodom import bundled_set_dirs, read_set
from odokit.io.robot_file import write_robot
from references import relerr

ROBOT = DiffDrive(0.2, 0.084, 0.085, 2796.8)
NOISE = WheelNoise(1e-3, 2e-3)


# ------------------------------------------------------------ cause 6: exact moments
@pytest.mark.parametrize("start", [(5e5, 4e6, 0.3), (1e6, 1e6, 0.0), (-1e7, 3e6, -2.0)])
def test_exact_far_from_the_origin_equals_the_origin(start: tuple[float, float, float]) -> None:
    """Relative coordinates: the covariance does not depend on where the path starts (bit
    for bit), the mean is the origin's shifted (to the rounding of the coordinates)."""
    moves = (np.array([3.0, 1.0, -0.5]), np.array([1.0, 1.5, 0.4]))
    c0 = np.diag([1e-4, 2e-4, 1e-3])
    here = exact_moments(*moves, 0.4, 3e-3, 2e-3, pose0=(0.0, 0.0, start[2]), cov0=c0)
    far = exact_moments(*moves, 0.4, 3e-3, 2e-3, pose0=start, cov0=c0)
    assert np.array_equal(far.cov, here.cov)
    assert np.all(np.linalg.eigvalsh(far.cov) > 0)
    shift = far.pose - here.pose
    assert np.allclose(shift[:2], start[:2], rtol=0, atol=4 * np.spacing(max(map(abs, start))))
    # and the first-order model agrees to second order in k there as well
    fo = dead_reckon(*moves, 0.4, 3e-3, 2e-3, pose0=start, cov0=c0)
    assert relerr(far.cov, fo.cov) < 1e-2


def _gaussian_heading_reference(
    d: float, mu: float, s: float, a: float, b: float
) -> tuple[np.ndarray, np.ndarray]:
    """A straight move d from N(0, diag(a, b, s^2)) at heading mu: Z = Z0 + d e^{iT}, by
    Gaussian characteristic functions and Stein's lemma, in 50-digit arithmetic."""
    mp.mp.dps = 50
    d, mu, s, a, b = (mp.mpf(v) for v in (d, mu, s, a, b))
    e1, e2 = mp.exp(-(s**2) / 2), mp.exp(-2 * s**2)
    ec, es = e1 * mp.cos(mu), e1 * mp.sin(mu)
    vcc = (1 + e2 * mp.cos(2 * mu)) / 2 - ec**2
    vss = (1 - e2 * mp.cos(2 * mu)) / 2 - es**2
    vcs = e2 * mp.sin(2 * mu) / 2 - ec * es
    mean = [d * ec, d * es, mu]
    cov = [
        [a + d * d * vcc, d * d * vcs, -d * s**2 * es],
        [d * d * vcs, b + d * d * vss, d * s**2 * ec],
        [-d * s**2 * es, d * s**2 * ec, s**2],
    ]
    return np.array(mean, dtype=float), np.array(cov, dtype=float)


@pytest.mark.parametrize("s", [1e-6, 1e-4, 1e-2, 0.3, 1.0])
@pytest.mark.parametrize("start", [(0.0, 0.0), (5e5, 4e6)])
def test_exact_gaussian_start_against_closed_form(s: float, start: tuple[float, float]) -> None:
    """No wheel noise, an uncertain start heading: every moment in closed form. Raw moments
    minus products of means lost all digits here (variances 1e-12 of |Z|^2); central
    moments keep them."""
    mu, a, b = 0.7, 1e-8, 3e-8
    ex = exact_moments([2.0], [2.0], 0.4, pose0=(*start, mu), cov0=np.diag([a, b, s * s]))
    mean, cov = _gaussian_heading_reference(2.0, mu, s, a, b)
    assert relerr(ex.cov, cov) < 1e-12
    assert np.allclose(ex.pose - (*start, 0.0), mean, rtol=1e-13, atol=1e-15 + 1e-16 * start[1])


def test_exact_noise_free_is_exactly_zero() -> None:
    ex = exact_moments([3.0, 1.0], [1.0, 2.0], 0.4, 0.0, 0.0, pose0=(1e6, -1e6, 0.0))
    assert not np.any(ex.cov) and ex.error == 0.0


# -------------------------------------------------------------------- cause 8: the filter
def test_fix_is_validated() -> None:
    z, c = np.zeros(2), np.eye(2)
    for t in (math.nan, math.inf, "1.0", True, None, np.nan):
        with pytest.raises(OdokitInputError, match="fix time `t`"):
            Fix(t, z, c)  # type: ignore[arg-type]
    for t in (np.float32(1.5), np.int64(2), 3, np.float64(4.0)):
        f = Fix(t, z, c)  # type: ignore[arg-type]
        assert type(f.t) is float and f.t == float(t)
    with pytest.raises(OdokitInputError, match="fix z"):
        Fix(1.0, np.array([True, False]), c)


def _counts(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.integers(300, 500, n), rng.integers(350, 560, n)


@pytest.mark.parametrize("frac", [0.2, 0.5, 0.999])
def test_fix_between_samples_is_applied_at_its_time(frac: float) -> None:
    """A fix at t = 5.00 + frac * 0.05 is applied to the state predicted to that time: the
    sample's arc split in proportion (run_with_fixes on the split log is the reference)."""
    tl, tr = _counts(200, 1)
    dt, k = 0.05, 100  # the fix falls inside sample k (from 5.00 to 5.05)
    fix = Fix(5.0 + frac * dt, np.array([2.0, 1.0, 0.3]), np.diag([1e-4, 1e-4, 1e-3]))
    f = PoseEKF(ROBOT, NOISE)
    f.update(0.0, 0, 0)
    cl, cr = np.cumsum(tl), np.cumsum(tr)
    for i in range(200):
        if i == k:
            f.correct(fix)  # newer than the state: held
            assert len(f.pending) == 1
        f.update(dt * (i + 1), int(cl[i]), int(cr[i]))
    assert not f.pending
    dl, dr = ROBOT.wheel_distances(tl, tr)
    sdl = np.concatenate((dl[:k], [frac * dl[k], (1 - frac) * dl[k]], dl[k + 1 :]))
    sdr = np.concatenate((dr[:k], [frac * dr[k], (1 - frac) * dr[k]], dr[k + 1 :]))
    ref = run_with_fixes(sdl, sdr, np.full(201, dt), ROBOT, [(k + 1, fix)], noise=NOISE)
    assert np.abs(f.pose - ref.poses[-1]).max() < 1e-12
    assert relerr(f.cov, ref.covs[-1]) < 1e-12


def test_fix_older_than_the_state_is_refused_and_changes_nothing() -> None:
    f = PoseEKF(ROBOT, NOISE)
    f.update(0.0, 0, 0)
    f.update(1.0, 1000, 1000)
    before = (f.pose, f.cov)
    with pytest.raises(OdokitInputError, match="older than the filter's state"):
        f.correct(Fix(0.5, np.zeros(2), np.eye(2)))
    assert np.array_equal(f.pose, before[0]) and np.array_equal(f.cov, before[1])
    with pytest.raises(OdokitInputError, match="`fix` to be a Fix"):
        f.correct((1.0, np.zeros(2), np.eye(2)))  # type: ignore[arg-type]
    f.correct(Fix(1.0 + 1e-15, np.zeros(2), np.eye(2)))  # the state's time, to rounding
    assert not f.pending


def _write_log(path: Path, n: int, seed: int, gt: np.ndarray | None = None) -> np.ndarray:
    tl, tr = _counts(n, seed)
    t = 0.05 * np.arange(1, n + 1)
    with path.open("w") as fh:
        fh.write("t,ticks_left,ticks_right" + (",gt_x,gt_y,gt_theta\n" if gt is not None else "\n"))
        for i in range(n):
            extra = "" if gt is None else "".join(f",{float(v)!r}" for v in gt[i])
            fh.write(f"{t[i]:.2f},{tl[i]},{tr[i]}{extra}\n")
    return np.column_stack((tl, tr))


def _filter_files(tmp_path: Path, fixes: str = "", name: str = "fixes") -> tuple[Path, Path]:
    robot = tmp_path / "r.toml"
    if not robot.exists():
        write_robot(robot, ROBOT, NOISE)
    fx = tmp_path / f"{name}.csv"
    fx.write_text("t,x,y,theta,var_x,var_y,var_theta\n" + fixes)
    return robot, fx


def test_cli_filter_equals_dead_reckon_without_fixes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The first row's ticks count (the filter ended 0.189 m where dead-reckon ended at
    0.283 m): every row equal to 1e-12."""
    log = tmp_path / "log.csv"
    _write_log(log, 300, 2)
    robot, fx = _filter_files(tmp_path)
    a, b = tmp_path / "f.csv", tmp_path / "d.csv"
    assert (
        cli(capsys, "filter", str(log), "--robot", str(robot), "--fixes", str(fx), "-o", str(a))[0]
        == 0
    )
    assert cli(capsys, "dead-reckon", str(log), "--robot", str(robot), "-o", str(b))[0] == 0
    fa, fb = (np.loadtxt(p, delimiter=",", skiprows=1) for p in (a, b))
    assert fa.shape == fb.shape == (300, 10)
    assert np.abs(fa[:, :4] - fb[:, :4]).max() < 1e-12
    assert np.abs(fa[:, 4:] - fb[:, 4:]).max() <= 1e-12 * np.abs(fb[:, 4:]).max()


def test_cli_filter_fix_between_rows_and_nees(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A fix at 5.01 (rows at 5.00 and 5.05) is applied; the NEES adds the ground truth's
    own covariance and wraps headings: a ground truth equal to the odometry plus 2 pi in
    heading scores 0, with the median and the share inside the 95 % bound reported."""
    n = 300
    tl, tr = _counts(n, 3)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    gt = integrate(dl, dr, ROBOT.wheel_base)[1:] + np.array([0.0, 0.0, 2 * math.pi])
    log = tmp_path / "log.csv"
    _write_log(log, n, 3, gt)
    robot, fx = _filter_files(tmp_path, "5.01,0.5,0.2,,1e-2,1e-2,\n")
    args = ("filter", str(log), "--robot", str(robot), "--fixes", str(fx), "--json")
    # a known start (without it: unknown until the fix), the fix not gated (it is 0.4 m
    # from the odometry)
    known = ("--cov0-diag", "0,0,0", "--gate", "none")
    status, out, err = cli(capsys, *args, *known, "-o", str(tmp_path / "f.csv"))
    assert status == 0, err
    d = json.loads(out)
    assert status == 0 and d["fixes_applied"] == 1
    assert d["gt_sigma"] == list(GROUND_TRUTH_SIGMA)
    assert {"nees_mean", "nees_median", "inside_95"} <= set(d)
    # before the fix the NEES is 0 exactly (errors 0, heading wrapped)
    assert d["inside_95"] > 0.3 and d["nees_median"] >= 0
    _, fx2 = _filter_files(tmp_path, name="none")
    status, out, _ = cli(capsys, *args[:5], str(fx2), "--json", "-o", str(tmp_path / "g.csv"))
    d = json.loads(out)
    assert d["nees_mean"] < 1e-12 and d["inside_95"] == 1.0
    for bad in ("-1e-3,1e-3,2e-3", "0,1e-3,2e-3", "1e-3,1e-3", "a,b,c", "nan,1,1"):
        assert_one_error_line(
            *cli(capsys, *args, f"--gt-sigma={bad}", "-o", str(tmp_path / "h.csv"))
        )


def test_cli_filter_takes_fractional_ticks_as_dead_reckon_does(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Fractional ticks (interpolated counts) are read by every command alike (one log
    reader, odokit.io.logs.read_wheel_log); filter refused them once."""
    log = tmp_path / "log.csv"
    log.write_text("t,ticks_left,ticks_right\n0.05,10,10\n0.10,10.5,10\n")
    robot, fx = _filter_files(tmp_path, name="none")
    args = ("--robot", str(robot), "-o")
    status, _, err = cli(
        capsys, "filter", str(log), "--fixes", str(fx), *args, str(tmp_path / "f.csv")
    )
    assert status == 0, err
    status, _, err = cli(capsys, "dead-reckon", str(log), *args, str(tmp_path / "d.csv"))
    assert status == 0, err
    filtered = np.loadtxt(tmp_path / "f.csv", delimiter=",", skiprows=1)
    reckoned = np.loadtxt(tmp_path / "d.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(filtered[:, 1:4], reckoned[:, 1:4], rtol=0, atol=1e-15)


# ------------------------------------------------ cause 10: wrong results accepted by design
def test_umbmark_refuses_runs_that_are_not_squares() -> None:
    runs = read_set(bundled_set_dirs("circular")[0]).runs
    with pytest.raises(OdokitInputError, match=r"UMBmark square.*total turn of -12\.\d+ rad"):
        umbmark(runs, ROBOT)
    square = read_set(bundled_set_dirs("square")[0])
    assert umbmark(square.runs, square.robot(), side=1.7).emax_after is not None


def test_cli_umbmark_on_circles_and_simulate_one_run(capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = cli(capsys, "calibrate", "umbmark", "--bundled", "circular")
    assert_one_error_line(status, out, err)
    assert "square" in err
    args = ("simulate", "--wheel-base", "0.4", "--k-left", "1e-3", "--move", "3,1")
    status, out, err = cli(capsys, *args, "--runs", "1", "--partitions", "10", "--seed", "1")
    assert_one_error_line(status, out, err)
    assert "at least 2 runs" in err


def test_cli_calibrate_noise_from_csv_equals_optiodom(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Plain CSV runs are one group (per sense), as one OptiOdom folder is."""
    folder = bundled_set_dirs("square")[0]
    st = read_set(folder)
    files = []
    for j, r in enumerate(st.runs):
        p = tmp_path / f"run{j}.csv"
        with p.open("w") as fh:
            fh.write("t,x,y,theta,ticks_left,ticks_right\n")
            for i in range(r.t.size):
                tl, tr = (r.ticks_left[i - 1], r.ticks_right[i - 1]) if i else (0.0, 0.0)
                g = r.gt[i]
                vals = (r.t[i], g[0], g[1], g[2], tl, tr)
                fh.write(",".join(repr(float(v)) for v in vals) + "\n")
        files.append(str(p))
    rb = st.robot()
    geometry = (
        f"--wheel-base={rb.wheel_base}",
        f"--left-diameter={rb.left_diameter}",
        f"--right-diameter={rb.right_diameter}",
        f"--ticks-per-rev={rb.ticks_per_rev}",
    )
    status, out, err = cli(capsys, "calibrate", "noise", "--csv", *files, *geometry, "--json")
    assert status == 0, err
    a = json.loads(out)
    status, out, _ = cli(capsys, "calibrate", "noise", "--optiodom", str(folder), "--json")
    b = json.loads(out)
    assert a["runs"] == b["runs"] == len(st.runs)
    assert a["k_right"] == pytest.approx(b["k_right"], rel=1e-6)


# ----------------------------------------------------------------- cause 11: API checks
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"wheel_base": True}, "`wheel_base` to be numeric"),
        ({"wheel_base": "0.4"}, "`wheel_base` to be numeric"),
        ({"k_left": 1e-3 + 1e-3j}, "`k_left` to be numeric"),
        ({"d_left": [True, False]}, "`d_left` to be numeric"),
        ({"pose0": ("0", 0, 0)}, "`pose0` to be numeric"),
    ],
)
def test_bools_strings_and_complex_are_not_numbers(kwargs: dict[str, object], match: str) -> None:
    args = {"d_left": [1.0, 2.0], "d_right": [1.0, 2.5], "wheel_base": 0.4} | kwargs
    with pytest.raises(OdokitInputError, match=match):
        dead_reckon(**args)  # type: ignore[arg-type]


def test_calibration_inputs_raise_input_errors() -> None:
    square = read_set(bundled_set_dirs("square")[0])
    runs, rb = square.runs, square.robot()
    cases = [
        (lambda: umbmark(None, rb), "`runs` to be a sequence"),  # type: ignore[arg-type]
        (lambda: umbmark([object()], rb), r"`runs\[0\]` to be a run"),
        (lambda: umbmark(runs, "robot"), "`robot` to be a DiffDrive"),  # type: ignore[arg-type]
        (lambda: umbmark(runs, rb, side=True), "`side` to be numeric"),
        (lambda: umbmark(runs, rb, side=-1.0), "`side` to be > 0"),
        (lambda: calibrate_trajectory(runs, rb, gt_sigma=(-1e-3, 1e-3, 2e-3)), "`gt_sigma`"),
        (lambda: calibrate_trajectory(runs, rb, window=True), "`window`"),  # type: ignore[arg-type]
        (lambda: calibrate_trajectory(runs, rb, k=(0.0, 0.0), gt_sigma=(0, 0, 0)), "singular"),
        (lambda: fit_noise([1]), "NoiseGroup"),  # type: ignore[list-item]
        (lambda: group_from_runs(np.zeros((1, 3)), [(1.0,)], 0.2), "`wheels`"),  # type: ignore[list-item]
        (lambda: group_from_runs(np.zeros((2, 3)), [([1.0], [1.0])], 0.2), "`errors` of shape"),
        (lambda: group_from_runs(np.zeros((1, 3)), [([1.0], [1.0])], True), "`wheel_base`"),
    ]
    for call, match in cases:
        with pytest.raises(OdokitInputError, match=match):
            call()
    e = np.zeros((3, 3))
    g = group_from_runs(e, [([1.0], [1.0])] * 3, 0.2)
    with pytest.raises(OdokitInputError, match="`gt_sigma`"):
        fit_noise([g], gt_sigma=(-1.0, 0.0, 0.0))


def test_nan_in_umbmark_errors_blames_the_errors() -> None:
    bad = np.array([[0.01, math.nan, 0.0]])
    with pytest.raises(OdokitInputError, match="`errors_cw` to be finite"):
        umbmark_from_errors(bad, np.zeros((1, 3)), ROBOT, 1.7)
    with pytest.raises(OdokitInputError, match="`errors_ccw` to have shape"):
        umbmark_from_errors(np.zeros((1, 3)), np.zeros(3), ROBOT, 1.7)


def test_estimator_takes_numpy_timestamps_and_checks_max_step() -> None:
    est = OdometryEstimator(ROBOT, NOISE)
    est.update(np.float32(0.5), 0, 0)
    est.update(np.int64(1), 100, 120)
    ref = OdometryEstimator(ROBOT, NOISE)
    ref.update(0.5, 0, 0)
    ref.update(1.0, 100, 120)
    assert np.array_equal(est.pose, ref.pose) and np.array_equal(est.twist, ref.twist)
    for t in (np.bool_(True), "2.0", np.float64(np.nan)):
        with pytest.raises(OdokitInputError, match="`t` to be a finite number"):
            est.update(t, 200, 200)  # type: ignore[arg-type]
    for bad in (-5, 0, True, 2.5):
        with pytest.raises(OdokitInputError, match="`max_step`"):
            OdometryEstimator(ROBOT, NOISE, max_step=bad)  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="`d_left` to be a finite number"):
        est.update_distances(0.1, math.nan, 0.0)


# ------------------------------------------------------- cause 12: the EKF's own covariances
def test_ekf_never_refuses_a_covariance_it_produced() -> None:
    """Rank-one priors, zero wheel noise, precise fixes: the Joseph form's rounding (a few
    ulp of the prior's norm) used to fail the PSD check of the state in 288 of 2000 runs."""
    rng = np.random.default_rng(1)
    for _ in range(400):
        v = rng.normal(size=3) * 10 ** rng.uniform(-3, 0)
        f = PoseEKF(ROBOT, WheelNoise(0.0, 0.0), cov0=np.outer(v, v))
        f.update(0.0, 0, 0)
        for k in range(1, 4):
            f.update(0.1 * k, int(rng.integers(0, 800)) * k, int(rng.integers(0, 800)) * k)
            m = 3 if rng.random() < 0.5 else 2
            f.correct(Fix(0.1 * k, rng.normal(size=m) * 0.1, np.eye(m) * 10 ** rng.uniform(-6, -2)))
            assert is_psd(f.cov)  # to rounding (64 eps of the norm)


def test_as_cov_tolerance_is_rounding_relative_to_the_norm() -> None:
    v = np.array([1.0, 1e-3, 0.3])
    c = np.outer(v, v)
    c[1, 1] -= 1e-17  # a rounding-level negative eigenvalue of a rank-one matrix
    assert np.array_equal(as_cov(c), c)
    c[1, 1] -= 1e-9  # not rounding
    with pytest.raises(OdokitInputError, match="positive semi-definite"):
        as_cov(c)


def test_ekf_correction_that_overflows_is_refused_and_changes_nothing() -> None:
    f = PoseEKF(ROBOT, NOISE, cov0=np.zeros((3, 3)))  # a known start: no start rule
    f.update(0.0, 0, 0)
    f.update(1.0, 1000, 1000)
    before = (f.pose, f.cov)
    with pytest.raises(OdokitInputError, match="`fix z` and `fix cov` to give a finite"):
        f.correct(Fix(1.0, np.array([1e308, -1e308]), np.eye(2) * 1e-300))
    assert np.array_equal(f.pose, before[0]) and np.array_equal(f.cov, before[1])

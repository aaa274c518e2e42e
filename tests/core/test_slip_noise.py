"""SlipNoise carried by every path that computes a covariance from a robot's noise:
dead reckoning (numpy and numba), the online estimator and its twist, the EKF, the Monte
Carlo, robot files and the CLI; refused where the model is eq. 4's alone.

References: Kelly's general engine (:func:`odokit.core.kelly.propagate`, where SlipNoise is
a DensitySource) and a seeded Monte Carlo within its sampling error."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from input_helpers import GEOMETRY, ROBOT, cli, refused, write_log
from odokit import DiffDrive, WheelNoise, dead_reckon
from odokit.core.banana import fit_banana
from odokit.core.classical import classical_predict
from odokit.core.ekf import LogFilter, PoseEKF, run_with_fixes
from odokit.core.error_model import ErrorModel, SlipNoise
from odokit.core.exact import exact_moments
from odokit.core.kelly import GyroNoise, Trajectory, propagate
from odokit.core.montecarlo import simulate
from odokit.core.online import OdometryEstimator
from odokit.errors import OdokitInputError
from odokit.io.robot_file import NOISE_KEYS, read_robot, write_robot
from references import relerr

B = 0.4
WHEELS = WheelNoise(0.003, 0.002)
SLIP = SlipNoise(along=0.004, turn_along=0.002, turn_heading=0.03)
FULL = WHEELS + SLIP
HAVE_NUMBA = importlib.util.find_spec("numba") is not None


def path(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Random wheel moves with spot turns, straight lines, backward arcs and big turns."""
    rng = np.random.default_rng(seed)
    dl = 0.05 + 0.1 * rng.standard_normal(n)
    dr = 0.05 + 0.1 * rng.standard_normal(n)
    kind = rng.integers(0, 4, n)
    dr = np.where(kind == 0, -dl, dr)  # spot turns
    dr = np.where(kind == 1, dl, dr)  # straight lines
    dl[:3], dr[:3] = [-0.3, 0.5, 0.0], [0.3, 0.5, 0.6]  # spot turn, line, big turn (1.5 rad)
    return dl, dr


def kelly(dl: np.ndarray, dr: np.ndarray, model: object, cov0: object = None) -> np.ndarray:
    t = Trajectory.from_wheels(dl, dr, B, (0.1, -0.2, 0.3))
    return propagate(t, model, cov0, engine="numpy").covs  # type: ignore[arg-type]


# ------------------------------------------------------------------ dead reckoning
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("engine", ["numpy", "numba"])
def test_dead_reckon_carries_slip_as_kelly(seed: int, engine: str) -> None:
    if engine == "numba" and not HAVE_NUMBA:
        pytest.skip("no numba")
    dl, dr = path(300, seed)
    cov0 = np.diag([1e-4, 2e-4, 1e-3])
    ref = kelly(dl, dr, FULL, cov0)
    r = dead_reckon(dl, dr, B, pose0=(0.1, -0.2, 0.3), cov0=cov0, noise=FULL, engine=engine)
    assert max(relerr(r.covs[k], ref[k]) for k in range(1, dl.size + 1)) < 1e-12
    # the slip is most of it: without it the covariance is clearly smaller
    wheel_only = dead_reckon(dl, dr, B, pose0=(0.1, -0.2, 0.3), cov0=cov0, noise=WHEELS)
    assert relerr(wheel_only.cov, ref[-1]) > 0.3


def test_dead_reckon_noise_forms() -> None:
    dl, dr = path(50, 3)
    a = dead_reckon(dl, dr, B, noise=FULL, engine="numpy").covs
    # loose k_left, k_right with a SlipNoise as noise; the sum in either order
    b = dead_reckon(dl, dr, B, WHEELS.k_left, WHEELS.k_right, noise=SLIP, engine="numpy").covs
    c = dead_reckon(dl, dr, B, noise=SLIP + WHEELS, engine="numpy").covs
    assert np.array_equal(a, b) and np.array_equal(a, c)
    # slip alone (no wheel noise) is Kelly's slip alone
    s = dead_reckon(dl, dr, B, noise=SLIP, pose0=(0.1, -0.2, 0.3), engine="numpy").covs
    assert relerr(s[-1], kelly(dl, dr, SLIP)[-1]) < 1e-12
    # a zero SlipNoise changes nothing, bit for bit
    w = dead_reckon(dl, dr, B, 0.003, 0.002, engine="numpy").covs
    assert np.array_equal(w, dead_reckon(dl, dr, B, noise=WHEELS + SlipNoise()).covs)
    with pytest.raises(OdokitInputError, match="`noise` or as `k_left, k_right`"):
        dead_reckon(dl, dr, B, 0.003, 0.0, noise=FULL)
    with pytest.raises(OdokitInputError, match="`noise` to be a WheelNoise, a SlipNoise"):
        dead_reckon(dl, dr, B, noise=WHEELS + GyroNoise(1e-6))
    with pytest.raises(OdokitInputError, match="`noise` to be a WheelNoise, a SlipNoise"):
        dead_reckon(dl, dr, B, noise="0.003")  # type: ignore[arg-type]


def test_slip_on_a_spot_turn_by_hand() -> None:
    """One spot turn by 1 rad: heading variance (k_L^2 + k_R^2) (B |dth| / 2) / B^2 plus
    turn_heading^2 |dth|; the position's that of the distance errors along the turn."""
    dth = 1.0
    r = dead_reckon([-0.5 * B * dth], [0.5 * B * dth], B, noise=FULL)
    qw = (WHEELS.k_left**2 + WHEELS.k_right**2) * 0.5 * B * dth / B**2
    assert r.cov[2, 2] == pytest.approx(qw + SLIP.turn_heading**2 * dth, rel=1e-14)
    # position: the distance errors (wheels' (q_L + q_R) / 4 and the slip's
    # turn_along^2 |dth|) spread uniformly over headings 0..dth: x by the mean of cos^2
    q_ss = (WHEELS.k_left**2 + WHEELS.k_right**2) * 0.5 * B * dth / 4 + SLIP.turn_along**2
    assert r.cov[0, 0] == pytest.approx(q_ss * (0.5 + np.sin(2 * dth) / 4), rel=1e-13)
    assert r.cov[1, 1] == pytest.approx(q_ss * (0.5 - np.sin(2 * dth) / 4), rel=1e-13)


# -------------------------------------------------------------- online estimator, EKF
ODO = DiffDrive(0.2, 0.084, 0.085, 2796.8)


def ticks(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    tl = np.round(30 + 40 * rng.standard_normal(n)).astype(int)
    tr = np.round(32 + 40 * rng.standard_normal(n)).astype(int)
    tr[::7] = -tl[::7]  # spot turns
    tr[3::7] = tl[3::7]  # straight lines
    return tl, tr


def test_estimator_and_ekf_carry_slip_as_dead_reckon() -> None:
    tl, tr = ticks(3000)
    est = OdometryEstimator(ODO, FULL, counter_bits=16)
    ekf = PoseEKF(ODO, FULL, counter_bits=16)
    cl = np.concatenate(([0], np.cumsum(tl))) % 2**16
    cr = np.concatenate(([0], np.cumsum(tr))) % 2**16
    for i in range(cl.size):
        est.update(0.05 * i, int(cl[i]), int(cr[i]))
        ekf.update(0.05 * i, int(cl[i]), int(cr[i]))
    dl, dr = ODO.wheel_distances(tl, tr)
    ref = dead_reckon(dl, dr, ODO, noise=FULL, engine="numpy")
    kel = propagate(Trajectory.from_wheels(dl, dr, ODO.wheel_base), FULL, engine="numpy")
    for got in (est, ekf):
        assert np.abs(got.pose - ref.pose).max() < 1e-12 * np.abs(ref.pose).max()
        assert relerr(got.cov, ref.cov) < 1e-12
    assert relerr(ref.cov, kel.cov) < 1e-12
    assert est.noise == WHEELS and est.slip == SLIP
    no_slip = dead_reckon(dl, dr, ODO, noise=WHEELS, engine="numpy")
    assert relerr(no_slip.cov, ref.cov) > 0.1


def test_twist_covariance_adds_the_slip_variances() -> None:
    est = OdometryEstimator(ODO, FULL)
    bare = OdometryEstimator(ODO, WHEELS)
    for e in (est, bare):
        e.update(0.0, 0, 0)
        e.update(0.1, -400, 300)
    dl, dr = ODO.wheel_distances(np.array(-400), np.array(300))
    ds, dth = 0.5 * abs(float(dl + dr)), abs(float(dr - dl)) / ODO.wheel_base
    extra = np.array(
        [[SLIP.along**2 * ds + SLIP.turn_along**2 * dth, 0.0], [0.0, SLIP.turn_heading**2 * dth]]
    )
    np.testing.assert_allclose(est.twist_cov - bare.twist_cov, extra / 0.01, rtol=1e-12)
    np.testing.assert_array_equal(est.twist, bare.twist)


def test_run_with_fixes_and_log_filter_without_fixes_equal_dead_reckon() -> None:
    tl, tr = ticks(500, 4)
    dl, dr = ODO.wheel_distances(tl, tr)
    dt = np.full(dl.size, 0.05)
    ref = dead_reckon(dl, dr, ODO, noise=FULL, engine="numpy")
    run = run_with_fixes(dl, dr, dt, ODO, [], noise=FULL)
    assert relerr(run.covs[-1], ref.cov) < 1e-12
    lf = LogFilter(ODO, FULL, [], 0.0)
    t = 0.05 * np.arange(1, dl.size + 1)
    out = lf.run(t, dl, dr)
    assert relerr(out[1][-1], ref.cov) < 1e-12
    np.testing.assert_allclose(out[0][-1], ref.pose, rtol=0, atol=1e-12)


def test_filters_with_fixes_agree_with_slip() -> None:
    """PoseEKF fed row by row, run_with_fixes and LogFilter: the same filter with slip."""
    from odokit.core.ekf import Fix

    tl, tr = ticks(300, 5)
    dl, dr = ODO.wheel_distances(tl, tr)
    a = Fix(5.0, np.array([0.1, 0.2]), np.eye(2) * 1e-4)
    c = Fix(10.0, np.array([0.2, 0.1, 0.3]), np.eye(3) * 4e-4)
    run = run_with_fixes(dl, dr, np.full(300, 0.05), ODO, [(100, a), (200, c)], noise=FULL)
    lf = LogFilter(ODO, FULL, [a, c], 0.0)
    out = lf.run(0.05 * np.arange(1, 301), dl, dr)
    f = PoseEKF(ODO, FULL)
    cl, cr = np.concatenate(([0], np.cumsum(tl))), np.concatenate(([0], np.cumsum(tr)))
    f.update(0.0, 0, 0)
    for i in range(1, 301):
        f.update(0.05 * i, int(cl[i]), int(cr[i]))
        assert relerr(f.cov, run.covs[i]) < 1e-10
        assert relerr(out[3][i - 1], run.covs[i]) < 1e-10  # predicted, before the fix
        for k, fix in ((100, a), (200, c)):
            if i == k:
                f.correct(fix)
    wheel = run_with_fixes(dl, dr, np.full(300, 0.05), ODO, [(100, a), (200, c)], noise=WHEELS)
    assert relerr(wheel.covs[-1], run.covs[-1]) > 0.1


# ------------------------------------------------------------------ Monte Carlo
@pytest.mark.parametrize("engine", ["numpy", "numba"])
def test_monte_carlo_matches_the_first_order_covariance(engine: str) -> None:
    if engine == "numba" and not HAVE_NUMBA:
        pytest.skip("no numba")
    # spot turns and short lines: the slip dominates, nonlinearity stays small
    dl = np.array([-0.2, 0.3, 0.15, 0.3, -0.1])
    dr = np.array([0.2, 0.3, -0.15, 0.35, 0.1])
    noise = WheelNoise(0.001, 0.001) + SlipNoise(0.002, 0.003, 0.04)
    n = 4000
    mc = simulate(dl, dr, B, noise=noise, runs=n, partitions=40, seed=5, engine=engine)
    fo = dead_reckon(dl, dr, B, noise=noise).cov
    wheel = dead_reckon(dl, dr, B, noise=WheelNoise(0.001, 0.001)).cov
    var, ref = np.diag(mc.cov), np.diag(fo)
    assert np.all(np.abs(var - ref) < 4 * ref * np.sqrt(2.0 / n)), (var, ref)
    assert np.all(np.diag(wheel) < 0.5 * ref)  # the slip dominates
    se = mc.standard_errors()["cov"]
    assert np.all(np.abs(mc.cov - fo) < 4 * se)


def test_monte_carlo_engines_agree_with_slip() -> None:
    pytest.importorskip("numba")
    kw = {"noise": FULL, "runs": 40, "partitions": 30, "seed": 2, "workers": 1}
    a = simulate([0.5, -0.3], [0.2, 0.3], B, engine="numpy", **kw)  # type: ignore[arg-type]
    b = simulate([0.5, -0.3], [0.2, 0.3], B, engine="numba", **kw)  # type: ignore[arg-type]
    np.testing.assert_allclose(a.samples, b.samples, rtol=0, atol=1e-12)
    c = simulate([0.5, -0.3], [0.2, 0.3], B, engine="numpy", **{**kw, "workers": 2})  # type: ignore[arg-type]
    assert np.array_equal(a.samples, c.samples)


def test_monte_carlo_zero_slip_is_bit_identical() -> None:
    kw = {"runs": 30, "partitions": 20, "seed": 9, "engine": "numpy"}
    a = simulate([3.0], [1.0], B, 0.003, 0.002, **kw)  # type: ignore[arg-type]
    b = simulate([3.0], [1.0], B, noise=WHEELS + SlipNoise(), **kw)  # type: ignore[arg-type]
    assert np.array_equal(a.samples, b.samples)


# --------------------------------------------------------------- refused (eq. 4 only)
@pytest.mark.parametrize(
    ("fn", "name"),
    [(classical_predict, "classical_predict"), (exact_moments, "exact_moments"),
     (fit_banana, "fit_banana")],
)  # fmt: skip
def test_eq4_only_functions_refuse_a_nonzero_slip(fn: object, name: str) -> None:
    with pytest.raises(OdokitInputError, match=rf"`noise`: {name} .* cannot carry") as info:
        fn([1.0], [0.5], B, noise=FULL)  # type: ignore[operator]
    assert "odokit.dead_reckon" in str(info.value)
    assert isinstance(info.value, ValueError)
    # a zero SlipNoise is fine, and equals the WheelNoise alone
    a = fn([1.0], [0.5], B, noise=WHEELS + SlipNoise())  # type: ignore[operator]
    b = fn([1.0], [0.5], B, noise=WHEELS)  # type: ignore[operator]
    if name != "fit_banana":
        assert np.array_equal(a.cov, b.cov)


# ------------------------------------------------------------------ robot files
def test_robot_file_slip_keys_round_trip(tmp_path: Path) -> None:
    assert NOISE_KEYS == ("k_left", "k_right", "along", "turn_along", "turn_heading")
    p = write_robot(tmp_path / "r.toml", ROBOT, FULL)
    text = p.read_text()
    assert "along = 0.004  # m^1/2\n" in text
    assert "turn_along = 0.002  # m/rad^1/2\n" in text
    assert "turn_heading = 0.03  # rad^1/2\n" in text
    rf = read_robot(p)
    assert rf.noise == FULL and isinstance(rf.noise, ErrorModel)
    # zero slip terms are not written, and read back as the WheelNoise alone
    plain = write_robot(tmp_path / "w.toml", ROBOT, WHEELS + SlipNoise())
    assert plain.read_text() == write_robot(tmp_path / "v.toml", ROBOT, WHEELS).read_text()
    assert read_robot(plain).noise == WHEELS
    q = tmp_path / "z.toml"
    q.write_text(GEOMETRY + "[noise]\nk_left = 0.002\nk_right = 0.003\nalong = 0\n")
    assert read_robot(q).noise == WheelNoise(0.002, 0.003)
    q.write_text(GEOMETRY + "[noise]\nk_left = 0.002\nk_right = 0.003\nturn_heading = 0.01\n")
    assert read_robot(q).noise == WheelNoise(0.002, 0.003) + SlipNoise(turn_heading=0.01)
    q.write_text(GEOMETRY + "[noise]\nk_left = 0.002\nk_right = 0.003\nalong = -1.0\n")
    with pytest.raises(OdokitInputError, match=r"z.toml: \[noise\]: Expected `along`"):
        read_robot(q)
    q.write_text(GEOMETRY + "[noise]\nk_left = 0.002\nk_right = 0.003\nalong = 'x'\n")
    with pytest.raises(OdokitInputError, match=r"`noise.along` must be a finite number"):
        read_robot(q)
    q.write_text(GEOMETRY + "[noise]\nturn_heading = 0.01\n")
    with pytest.raises(OdokitInputError, match=r"\[noise\] lacks k_left, k_right"):
        read_robot(q)
    with pytest.raises(OdokitInputError, match="`noise` to be a WheelNoise, a SlipNoise"):
        write_robot(tmp_path / "g.toml", ROBOT, WHEELS + GyroNoise(1e-6))
    assert not (tmp_path / "g.toml").exists()


# ------------------------------------------------------------------ command line
SLIP_CLI = SlipNoise(along=0.01, turn_along=0.005, turn_heading=0.05)
FULL_CLI = WheelNoise(0.002, 0.003) + SLIP_CLI  # input_helpers.NOISE plus slip


@pytest.fixture()
def slip_robot(tmp_path: Path) -> Path:
    return write_robot(tmp_path / "robot.toml", ROBOT, FULL_CLI)


def rows_log(tmp_path: Path) -> tuple[Path, np.ndarray, np.ndarray]:
    tl = np.array([10, -20, 15, 30, -8, 12, 40, 25])
    tr = np.array([11, 20, 15, 10, 8, 12, -40, 30])  # a spot turn, a line, ...
    rows = [f"{0.1 * (i + 1):.1f},{a},{b}" for i, (a, b) in enumerate(zip(tl, tr, strict=True))]
    log = write_log(tmp_path / "log.csv", rows)
    return log, *ROBOT.wheel_distances(tl, tr)


def six(covs: np.ndarray) -> np.ndarray:
    i, j = np.triu_indices(3)
    return covs[:, i, j]


def test_cli_dead_reckon_and_filter_carry_the_robot_files_slip(
    tmp_path: Path, slip_robot: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log, dl, dr = rows_log(tmp_path)
    ref = dead_reckon(dl, dr, ROBOT, noise=FULL_CLI)
    out = tmp_path / "o.csv"
    r = ["--robot", str(slip_robot), "--no-progress"]
    code, _, err = cli(capsys, "dead-reckon", str(log), *r, "-o", str(out))
    assert code == 0, err
    got = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(got[:, 1:4], ref.poses[1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:, 4:], six(ref.covs[1:]), rtol=1e-12, atol=1e-18)
    assert got[-1, 9] > 1.5 * dead_reckon(dl, dr, ROBOT, noise=WheelNoise(0.002, 0.003)).cov[2, 2]
    fixes = tmp_path / "fixes.csv"
    fixes.write_text("t,x,y,var_x,var_y\n50.0,0.0,0.0,1e-4,1e-4\n")  # after the log: unused
    fo = tmp_path / "f.csv"
    outside = "--allow-fixes-outside"  # refused otherwise: a fix in another clock or unit
    code, _, err = cli(
        capsys,
        "filter",
        str(log),
        *r,
        "--fixes",
        str(fixes),
        outside,
        "--cov0-diag",
        "0,0,0",
        "-o",
        str(fo),
    )
    assert code == 0, err
    filt = np.loadtxt(fo, delimiter=",", skiprows=1)
    np.testing.assert_allclose(filt[:, 4:], got[:, 4:], rtol=1e-12, atol=1e-18)


def test_cli_predict_carries_or_refuses_the_slip(
    slip_robot: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    r = ["predict", "--robot", str(slip_robot), "--move", "-0.2,0.2", "--move", "1,0.8"]
    dl, dr = np.array([-0.2, 1.0]), np.array([0.2, 0.8])
    code, out, err = cli(capsys, *r, "--json")
    assert code == 0, err
    ref = dead_reckon(dl, dr, ROBOT, noise=FULL_CLI).cov
    np.testing.assert_allclose(json.loads(out)["cov"], ref, rtol=1e-12)
    # the flags set the wheel noise; the file's slip stays
    code, out, _ = cli(capsys, *r, "--json", "--k-left", "0.001", "--k-right", "0.001")
    ref = dead_reckon(dl, dr, ROBOT, noise=WheelNoise(0.001, 0.001) + SLIP_CLI).cov
    np.testing.assert_allclose(json.loads(out)["cov"], ref, rtol=1e-12)
    code, out, _ = cli(capsys, *r, "--json", "--model", "kelly")
    kel = propagate(Trajectory.from_wheels(dl, dr, ROBOT.wheel_base), FULL_CLI).cov
    np.testing.assert_allclose(json.loads(out)["cov"], kel, rtol=1e-12)
    for model in ("classical", "exact"):
        line = refused(capsys, *r, "--model", model)
        assert f"SlipNoise terms (along, turn_along, turn_heading) that --model {model}" in line
        assert str(slip_robot) in line
    line = refused(capsys, *r, "--model", "kelly", "--heading", "direct")
    assert "that --heading direct cannot carry" in line
    code, out, _ = cli(capsys, *r, "--json", "--no-noise", "--model", "exact")  # no noise at all
    assert code == 0


def test_cli_simulate_and_requirement_carry_the_slip(
    slip_robot: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mv = ["--move", "-0.2,0.2", "--move", "0.5,0.5"]
    kw = ["--runs", "50", "--partitions", "10", "--seed", "3", "--json", "--no-progress"]
    code, out, err = cli(capsys, "simulate", "--robot", str(slip_robot), *mv, *kw)
    assert code == 0, err
    ref = simulate([-0.2, 0.5], [0.2, 0.5], ROBOT, noise=FULL_CLI, runs=50, partitions=10, seed=3)
    np.testing.assert_array_equal(json.loads(out)["cov"], ref.cov.tolist())
    code, out, err = cli(
        capsys, "requirement", "--robot", str(slip_robot), *mv, "--max-std-theta", "0.01",
        "--json",
    )  # fmt: skip
    assert code == 0, err
    params = json.loads(out)["parameters"]
    f = json.loads(out)["variance_scale"]
    assert params["turn_heading"] == pytest.approx(SLIP_CLI.turn_heading * np.sqrt(f))
    scaled = dead_reckon([-0.2, 0.5], [0.2, 0.5], ROBOT, noise=FULL_CLI.scaled(f)).cov
    assert np.sqrt(scaled[2, 2]) == pytest.approx(0.01, rel=1e-9)


def test_ros_twist_helper_adds_the_slip() -> None:
    from odokit.core.online import twist

    dl, dr = np.array([0.01, -0.02]), np.array([0.012, 0.02])
    dt = np.array([0.1, 0.05])
    var = WHEELS.variances(dl, dr)
    _, c0 = twist(dl, dr, dt, B, *var)
    _, c1 = twist(dl, dr, dt, B, *var, slip=SLIP)
    s_ss, s_tt = SLIP.input_variances(0.5 * (dl + dr), (dr - dl) / B)
    np.testing.assert_allclose(c1[:, 0, 0] - c0[:, 0, 0], s_ss / dt**2, rtol=1e-12)
    np.testing.assert_allclose(c1[:, 1, 1] - c0[:, 1, 1], s_tt / dt**2, rtol=1e-12)
    assert np.array_equal(c1[:, 0, 1], c0[:, 0, 1])
    # the estimator's twist covariance is the same helper's, sample by sample
    est = OdometryEstimator(ODO, FULL)
    est.update_distances(0.05, -0.02, 0.02)
    _, c = twist(np.array(-0.02), np.array(0.02), np.array(0.05), ODO.wheel_base,
                 *WHEELS.variances(-0.02, 0.02), slip=SLIP)  # fmt: skip
    np.testing.assert_allclose(est.twist_cov, c, rtol=1e-12)

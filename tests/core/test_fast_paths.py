"""The fast paths agree with their references to 1e-12 (issue 15; correctness, not timing).

* the online estimator's float update (``odokit.core._scalar``) vs :func:`dead_reckon`;
* the numpy engine in cache-sized chunks vs a plain sample-by-sample recursion, across
  chunk boundaries and far from the origin;
* the compiled engine vs the numpy engine;
* the vectorized classical model vs the move-by-move loop it replaced (kept below);
* the table behind ``n_terms`` vs the direct rule it replaces;
* lazy ``import odokit``: the same names; no numpy nor typing for ``--help``.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys

import numpy as np
import pytest

import odokit
from odokit import DiffDrive, WheelNoise, classical_predict, classical_step, dead_reckon
from odokit.core import _scalar, engine
from odokit.core._moments import _TAIL, MOMENT_NAMES, SERIES, arc_moments, n_terms
from odokit.core.online import OdometryEstimator
from references import relerr

ROBOT = DiffDrive(0.2, 0.084, 0.085, 2796.8)
NOISE = WheelNoise(1e-3, 2e-3)
needs_numba = pytest.mark.skipif(
    importlib.util.find_spec("numba") is None, reason="numba not installed"
)


def wheel_log(n: int, seed: int, turn: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    ds = 0.03 + 0.01 * rng.standard_normal(n)
    dth = turn * rng.standard_normal(n)
    dth[:: max(1, n // 7)] = 0.0  # straight samples (L = R) among them
    return ds - 0.15 * dth, ds + 0.15 * dth


def recursion(dl, dr, b, kl, kr, pose0, cov0):  # type: ignore[no-untyped-def]
    """The reference: Chong & Kleeman eq. 23 sample by sample with numpy 3 x 3 matrices."""
    poses = odokit.integrate(dl, dr, b, pose0)
    u = odokit.arc_covariance(dl, dr, b, kl, kr, heading0=poses[:-1, 2])
    covs = np.empty((dl.size + 1, 3, 3))
    covs[0] = cov0
    for i in range(dl.size):
        d = poses[i + 1] - poses[i]
        t = np.array([[1.0, 0.0, -d[1]], [0.0, 1.0, d[0]], [0.0, 0.0, 1.0]])
        covs[i + 1] = t @ covs[i] @ t.T + u[i]
    return poses, covs


# ----------------------------------------------------------------- online estimator
@pytest.mark.parametrize("quantization", [False, True])
def test_estimator_float_update_equals_dead_reckon(quantization: bool) -> None:
    rng = np.random.default_rng(3)
    tl = np.round(30 + 25 * rng.standard_normal(3000)).astype(int)
    tr = np.round(32 + 25 * rng.standard_normal(3000)).astype(int)
    tl[::500] = 4000  # a few sharp turns: |dtheta| >= 1 rad takes the closed forms
    est = OdometryEstimator(ROBOT, NOISE, quantization=quantization, pose0=(2.0, -1.0, 0.3))
    cl, cr = np.concatenate(([0], np.cumsum(tl))), np.concatenate(([0], np.cumsum(tr)))
    for i in range(cl.size):
        est.update(0.05 * i, int(cl[i]), int(cr[i]))
    dl, dr = ROBOT.wheel_distances(tl, tr)
    ref = dead_reckon(dl, dr, ROBOT.wheel_base, 1e-3, 2e-3, pose0=(2.0, -1.0, 0.3))
    assert np.abs(est.pose - ref.pose).max() < 1e-12 * np.abs(ref.pose).max()
    if not quantization:
        assert relerr(est.cov, ref.cov) < 1e-12
    assert est.twist.shape == (2,) and est.twist_cov.shape == (2, 2)


@pytest.mark.parametrize("a", [0.0, 1e-9, -3e-4, 0.02, 0.5, -0.999, 1.0, 2.5, 2 * math.pi])
def test_float_moments_equal_vectorized(a: float) -> None:
    ref = arc_moments(np.array([a]))
    got = _scalar.arc_moments_float(a)
    for name, v in zip(MOMENT_NAMES, got, strict=True):
        assert abs(v - ref[name][0]) <= 1e-15 * max(1.0, abs(ref[name][0])), name


def test_n_terms_table_equals_the_direct_rule() -> None:
    def direct(a_max: float) -> int:  # the rule before issue 15, evaluated per call
        need = 1
        for parity, coef in SERIES.values():
            scale = np.abs(coef) * a_max ** (2 * np.arange(coef.size) + parity)
            lead = scale[np.flatnonzero(coef)[0]]
            big = np.flatnonzero(scale > _TAIL * lead)
            need = max(need, int(big[-1]) + 2 if big.size else 1)
        return min(need, SERIES["cc"][1].size)

    rng = np.random.default_rng(0)
    for a in np.concatenate(
        ([0.0, 0.5, 0.999999], rng.uniform(0, 1, 300), 10 ** rng.uniform(-12, 0, 300))
    ):
        assert n_terms(float(a)) == direct(float(a)), a


# ------------------------------------------------------------------------ engines
@pytest.mark.parametrize("n", [1, 255, engine._CHUNK, 2 * engine._CHUNK + 300])
def test_chunked_numpy_engine_equals_the_recursion(n: int) -> None:
    dl, dr = wheel_log(n, seed=n)
    pose0 = np.array([1e4, -3e3, 0.7])  # far from the origin: blocking must hold
    cov0 = np.diag([1e-4, 2e-4, 1e-5])
    poses, covs = recursion(dl, dr, 0.3, 1e-3, 2e-3, pose0, cov0)
    r = dead_reckon(dl, dr, 0.3, 1e-3, 2e-3, pose0=pose0, cov0=cov0, engine="numpy")
    assert np.array_equal(r.poses, poses)  # same running sums, chunked or not
    assert relerr(r.covs, covs) < 1e-12
    assert r.covs.flags.c_contiguous


def test_chunked_accumulate_equals_one_pass() -> None:
    n = 3 * engine._CHUNK + 17
    dl, dr = wheel_log(n, seed=5)
    poses = odokit.integrate(dl, dr, 0.3)
    u = np.abs(np.random.default_rng(1).standard_normal((6, n))) * 1e-6
    cov0 = np.diag([1e-3, 1e-3, 1e-4])
    got = engine.accumulate_covariance(poses, u, cov0)
    p = cov0.copy()
    full = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])
    for i in range(n):
        d = poses[i + 1] - poses[i]
        t = np.array([[1.0, 0.0, -d[1]], [0.0, 1.0, d[0]], [0.0, 0.0, 1.0]])
        p = t @ p @ t.T + u[full, i].reshape(3, 3)
        if i + 1 in (1, engine._CHUNK, engine._CHUNK + 1, n):  # across chunk boundaries
            assert relerr(got[i + 1], p) < 1e-12, i


@needs_numba
@pytest.mark.parametrize("seed", [0, 1])
def test_numba_engine_equals_numpy_engine(seed: int) -> None:
    n = 2 * engine._CHUNK + 11
    dl, dr = wheel_log(n, seed, turn=0.4)
    dl[::997] += 0.5  # turns of more than 1 rad in one sample
    cov0 = np.diag([1e-4, 2e-4, 1e-5])
    a = dead_reckon(dl, dr, 0.3, 1e-3, 2e-3, pose0=(5.0, -2.0, 1.0), cov0=cov0, engine="numpy")
    c = dead_reckon(dl, dr, 0.3, 1e-3, 2e-3, pose0=(5.0, -2.0, 1.0), cov0=cov0, engine="numba")
    assert np.abs(a.poses - c.poses).max() < 1e-12 * np.abs(a.poses).max()
    assert relerr(c.covs, a.covs) < 1e-12


@needs_numba
def test_expect_samples_loads_the_kernel_for_long_logs() -> None:
    code = (
        "import sys; from odokit.core import engine\n"
        "engine.expect_samples(10); a = 'numba' in sys.modules\n"
        "engine.expect_samples(engine._KERNEL_ALWAYS)\n"
        "print(a, 'numba' in sys.modules, engine.use_kernel('auto', engine._KERNEL_WARM))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "True"]


# ---------------------------------------------------------------------- classical
def classical_loop(dl, dr, b, kl, kr, pose0, cov0):  # type: ignore[no-untyped-def]
    """classical_predict before issue 15: classical_step move by move."""
    pose, cov = np.asarray(pose0, dtype=float), np.asarray(cov0, dtype=float)
    poses, covs = [pose], [cov]
    for left, right in zip(dl, dr, strict=True):
        q = kl * kl * abs(left) + kr * kr * abs(right)
        pose, cov = classical_step(
            pose, cov, 0.5 * (left + right), (right - left) / b, 0.25 * q, q / (b * b)
        )
        poses.append(pose)
        covs.append(cov)
    return np.array(poses), np.array(covs)


@pytest.mark.parametrize("n", [1, 300, engine._CHUNK + 5])
def test_vectorized_classical_equals_the_loop(n: int) -> None:
    dl, dr = wheel_log(n, seed=7, turn=0.3)
    pose0, cov0 = (300.0, -40.0, 2.0), np.diag([1e-4, 3e-4, 2e-5])
    poses, covs = classical_loop(dl, dr, 0.4, 3e-3, 2e-3, pose0, cov0)
    r = classical_predict(dl, dr, 0.4, 3e-3, 2e-3, pose0=pose0, cov0=cov0)
    assert np.array_equal(r.poses, poses)
    assert relerr(r.covs, covs) < 1e-12


# ------------------------------------------------------------------------ start-up
def test_lazy_package_names() -> None:
    assert set(odokit.__all__) <= set(dir(odokit))
    for name in odokit.__all__:
        assert getattr(odokit, name) is not None
    with pytest.raises(AttributeError):
        odokit.no_such_name  # noqa: B018


@pytest.mark.parametrize("run", ["import odokit", "from odokit.cli import main; main(['--help'])"])
def test_help_does_not_import_numpy(run: str) -> None:
    """Nor typing nor the shared options (the target: <= 60 ms)."""
    slow = ("numpy", "typing", "odokit.cli._options")
    code = f"import sys\ntry:\n    {run}\nexcept SystemExit:\n    pass\n"
    code += f"print([m for m in {slow} if m in sys.modules], file=sys.stderr)\n"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stderr.strip() == "[]"


# ----------------------------------------------------------------- EKF (issue 15)
def _fixes(rng: np.random.Generator, times: np.ndarray) -> list:  # type: ignore[type-arg]
    from odokit.core.ekf import Fix

    out = []
    for t in times:
        pose = rng.random() < 0.5
        z = rng.standard_normal(3 if pose else 2) * 0.05 + [0.3, 0.1, 0.2][: 3 if pose else 2]
        var = np.array([2e-4, 1e-4, 1e-3][: z.size]) * (1 + rng.random(z.size))
        out.append(Fix(float(t), z, np.diag(var)))
    return out


def test_float_correction_equals_numpy_reference() -> None:
    from odokit.core.ekf import Fix

    rng = np.random.default_rng(5)
    for _ in range(300):
        a = rng.standard_normal((3, 3)) * 0.03
        p = a @ a.T + np.diag([1e-4, 1e-4, 1e-3])
        m = int(rng.choice([2, 3]))
        b = rng.standard_normal((m, m)) * 0.01
        fix = Fix(0.0, rng.standard_normal(m), b @ b.T + np.eye(m) * 1e-4)
        x = rng.standard_normal(3) * 3
        xr, pr = _scalar.correct_reference(x, p, fix.z, fix.cov)
        pose, six = tuple(x.tolist()), _scalar.six_of(p)
        got = _scalar.correct_float(pose, six, fix.z.tolist(), fix.cov.tolist())  # type: ignore[arg-type]
        assert got is not None
        assert np.abs(np.array(got[0]) - xr).max() < 1e-12 * np.abs(xr).max()
        assert relerr(_scalar.matrix(got[1]), pr) < 1e-12


@pytest.mark.parametrize(
    "cov",
    [np.diag([1e-4, 2e-4]), np.array([[1e-4, 1e-12], [1e-12, 1e-4]]), np.diag([1.0, 0.0, 1.0]),
     np.array([[1.0, 2.0], [2.0, 1.0]]), np.array([[1.0, 0.5], [0.4, 1.0]])],
)  # fmt: skip
def test_fix_float_checks_agree_with_reference(cov: np.ndarray) -> None:
    from odokit.core.ekf import Fix
    from odokit.errors import OdokitInputError

    z = np.zeros(cov.shape[0])
    try:
        ref = Fix(0.0, z, cov.tolist())  # lists: the numpy checks
    except OdokitInputError:
        with pytest.raises(OdokitInputError):
            Fix(0.0, z, cov)
        return
    assert np.array_equal(Fix(0.0, z, cov).cov, ref.cov)


def test_pose_ekf_float_update_and_correct_equal_reference() -> None:
    """PoseEKF (floats) against dead_reckon + the numpy correction, fixes at readings."""
    from odokit.core.ekf import PoseEKF

    rng = np.random.default_rng(8)
    tl = np.round(30 + 20 * rng.standard_normal(400)).astype(int)
    tr = np.round(32 + 20 * rng.standard_normal(400)).astype(int)
    fixes = _fixes(rng, 0.05 * np.arange(50, 400, 50))
    f = PoseEKF(ROBOT, NOISE, pose0=(1.0, 2.0, 0.5))
    f.update(0.0, 0, 0)
    cl, cr = np.cumsum(tl), np.cumsum(tr)
    x, p = np.array([1.0, 2.0, 0.5]), np.zeros((3, 3))
    dl, dr = ROBOT.wheel_distances(tl, tr)
    start = 0
    for fix in [*fixes, None]:
        stop = 400 if fix is None else round(fix.t / 0.05)
        for i in range(start, stop):
            f.update(0.05 * (i + 1), int(cl[i]), int(cr[i]))
        r = dead_reckon(dl[start:stop], dr[start:stop], ROBOT, pose0=x, cov0=p, noise=NOISE)
        x, p = r.pose, r.cov
        if fix is not None:
            f.correct(fix)
            x, p = _scalar.correct_reference(x, p, fix.z, fix.cov)
        assert np.abs(f.pose - x).max() < 1e-12 * np.abs(x).max()
        assert relerr(f.cov, p) < 1e-12
        start = stop


def _pose_ekf_rows(t, tl, tr, fixes, t_ref):  # type: ignore[no-untyped-def]
    """The reference of LogFilter: PoseEKF fed row by row, as ``odokit filter`` 0.2 ran."""
    from odokit.core.ekf import PoseEKF, same_time

    ekf = PoseEKF(ROBOT, NOISE)
    res = [np.empty((t.size, 3)), np.empty((t.size, 3, 3)), np.empty((t.size, 3)),
           np.empty((t.size, 3, 3))]  # fmt: skip
    cl, cr = np.cumsum(tl), np.cumsum(tr)
    k = 0
    while k < len(fixes) and fixes[k].t < t_ref and not same_time(fixes[k].t, t_ref):
        k += 1  # before the log: outside, not applied
    while k < len(fixes) and (fixes[k].t <= t_ref or same_time(fixes[k].t, t_ref)):
        ekf.correct(fixes[k])
        k += 1
    ekf.update(t_ref, 0, 0)
    for i in range(t.size):
        ti = float(t[i])
        while k < len(fixes) and fixes[k].t < ti and not same_time(fixes[k].t, ti):
            ekf.correct(fixes[k])
            k += 1
        ekf.update(ti, int(cl[i]), int(cr[i]))
        res[2][i], res[3][i] = ekf.pose, ekf.cov
        while k < len(fixes) and (fixes[k].t <= ti or same_time(fixes[k].t, ti)):
            ekf.correct(fixes[k])
            k += 1
        res[0][i], res[1][i] = ekf.pose, ekf.cov
    return res, k


@pytest.mark.parametrize("chunk", [37, 1000])
def test_log_filter_equals_pose_ekf_row_by_row(chunk: int) -> None:
    """Fixes between rows (several in one row, one at its very end), at rows, within 1e-12
    of a row, before the first cycle, after the end; chunks of the log."""
    from odokit.core.ekf import LogFilter

    rng = np.random.default_rng(11)
    n = 700
    t = 0.05 * np.arange(1, n + 1) + 0.01 * rng.random(n)
    tl = np.round(30 + 20 * rng.standard_normal(n)).astype(int)
    tr = np.round(32 + 20 * rng.standard_normal(n)).astype(int)
    t_ref = float(t[0] - (t[1] - t[0]))
    times = np.concatenate((
        [t_ref - 1.0, t_ref, 0.5 * (t_ref + t[0])],
        t[::53], t[5::61] * (1 + 5e-13), 0.5 * (t[9::47] + t[10::47]),
        [t[100] + 0.3 * (t[101] - t[100]), t[100] + 0.6 * (t[101] - t[100]), t[101] - 1e-9],
        [t[-1] + 1.0],
    ))  # fmt: skip
    fixes = _fixes(rng, np.sort(times))
    ref, k = _pose_ekf_rows(t, tl, tr, fixes, t_ref)
    lf = LogFilter(ROBOT, NOISE, fixes, t_ref)
    dl, dr = ROBOT.wheel_distances(tl, tr)
    parts = [lf.run(t[i : i + chunk], dl[i : i + chunk], dr[i : i + chunk])
             for i in range(0, n, chunk)]  # fmt: skip
    assert lf.applied == k - 1 == len(fixes) - 2  # one before the log, one after it
    assert lf.counts.outside == 2 and lf.counts.rejected == lf.counts.no_effect == 0
    for j in range(4):
        got = np.concatenate([p[j] for p in parts])
        assert relerr(got, ref[j]) < 1e-12, j


# ----------------------------------------------------------------- lazy sub-parsers
def test_lazy_command_list_matches_the_command_modules() -> None:
    """``odokit --help`` lists every command with the help its module gives; a command's
    own parser is the same built alone as among all."""
    import argparse

    from odokit.cli import COMMAND_HELP, COMMANDS, build_parser

    full = build_parser()
    sub = next(a for a in full._actions if isinstance(a, argparse._SubParsersAction))
    assert {a.dest: a.help for a in sub._choices_actions} == COMMAND_HELP
    assert [c.NAME for c in COMMANDS] == list(COMMAND_HELP)
    assert build_parser(["--help"]).format_help() == full.format_help()
    for name in COMMAND_HELP:
        alone = build_parser([name, "--help"])
        s = next(a for a in alone._actions if isinstance(a, argparse._SubParsersAction))
        assert s.choices[name].format_help() == sub.choices[name].format_help(), name


def test_filter_reads_logs_as_dead_reckon(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """``odokit filter`` (streamed, issue 14): increments, cumulative 16-bit counts and
    distances of one run give the same trajectory; --counter-bits needs --cumulative."""
    from odokit.cli import main

    rng = np.random.default_rng(2)
    n = 300
    t = 0.05 * np.arange(1, n + 1)
    tl = np.round(30 + 9 * rng.standard_normal(n))
    tr = np.round(33 + 9 * rng.standard_normal(n))
    tl[0] = tr[0] = 0.0  # cumulative counts: the first row is the reference, no motion
    dl, dr = ROBOT.wheel_distances(tl, tr)
    robot = tmp_path / "robot.toml"
    robot.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.085\n"
        "ticks_per_rev = 2796.8\n[noise]\nk_left = 0.001\nk_right = 0.002\n"
    )
    fixes = tmp_path / "fixes.csv"
    fixes.write_text("t,x,y,theta,var_x,var_y,var_theta\n3.025,0.4,0.1,,1e-4,1e-4,\n")
    logs = {
        "inc": ("t,ticks_left,ticks_right", np.column_stack((t, tl, tr)), []),
        "cum": ("t,ticks_left,ticks_right",
                np.column_stack((t, np.cumsum(tl) % 65536, np.cumsum(tr) % 65536)),
                ["--cumulative", "--counter-bits", "16"]),
        "dist": ("t,d_left,d_right", np.column_stack((t, dl, dr)), ["--distances"]),
    }  # fmt: skip
    out = {}
    for name, (head, table, flags) in logs.items():
        log = tmp_path / f"{name}.csv"
        np.savetxt(log, table, fmt="%.17g", delimiter=",", header=head, comments="")
        o = tmp_path / f"{name}_out.csv"
        argv = ["filter", str(log), "--robot", str(robot), "--fixes", str(fixes), "-o", str(o)]
        assert main([*argv, *flags, "--no-progress"]) == 0, capsys.readouterr().err
        out[name] = np.loadtxt(o, delimiter=",", skiprows=1)
    assert relerr(out["dist"], out["inc"]) < 1e-12
    assert relerr(out["cum"], out["inc"]) < 1e-12
    assert main(["filter", "x.csv", "--robot", str(robot), "--fixes", str(fixes), "-o",
                 str(tmp_path / "y.csv"), "--counter-bits", "16"]) == 2  # fmt: skip
    assert "--counter-bits applies to --cumulative" in capsys.readouterr().err

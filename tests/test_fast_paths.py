"""The fast paths agree with their references to 1e-12 (issue 15; correctness, not timing).

* the online estimator's float update (``odokit.core._scalar``) vs :func:`dead_reckon`;
* the numpy engine in cache-sized chunks vs a plain sample-by-sample recursion, across
  chunk boundaries and far from the origin;
* the compiled engine vs the numpy engine;
* the vectorized classical model vs the move-by-move loop it replaced (kept below);
* the table behind ``n_terms`` vs the direct rule it replaces;
* lazy ``import odokit``: the same names, and no numpy for ``--help``.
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
    code = f"import sys\ntry:\n    {run}\nexcept SystemExit:\n    pass\n"
    code += "print('numpy' in sys.modules, file=sys.stderr)\n"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stderr.strip() == "False"

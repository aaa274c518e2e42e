"""dead_reckon: shapes, agreement with a sample-by-sample recursion, far from the origin."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from odokit import arc_covariance, dead_reckon, integrate, propagate_arc
from odokit.core.engine import _BLOCK
from references import relerr


def sequential(
    dl: np.ndarray,
    dr: np.ndarray,
    b: float,
    kl: float,
    kr: float,
    pose0: np.ndarray,
    cov0: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """P_k = T P_{k-1} T^T + U_k, one sample at a time (Chong & Kleeman eq. 23)."""
    poses = integrate(dl, dr, b, pose0)
    u = arc_covariance(dl, dr, b, kl, kr, heading0=poses[:-1, 2])
    covs = np.empty((len(dl) + 1, 3, 3))
    covs[0] = p = cov0
    t = np.eye(3)
    for i in range(len(dl)):
        t[0, 2] = -(poses[i + 1, 1] - poses[i, 1])
        t[1, 2] = poses[i + 1, 0] - poses[i, 0]
        p = t @ p @ t.T + u[i]
        covs[i + 1] = p
    return poses, covs


def test_shapes_and_initial_state() -> None:
    r = dead_reckon(
        [0.1, 0.2, 0.1], [0.1, 0.1, 0.3], 0.4, 0.01, 0.01, pose0=(1, 2, 3), cov0=np.eye(3) * 1e-4
    )
    assert r.poses.shape == (4, 3) and r.covs.shape == (4, 3, 3)
    assert r.poses[0].tolist() == [1.0, 2.0, 3.0]
    assert np.array_equal(r.covs[0], np.eye(3) * 1e-4)
    assert np.array_equal(r.pose, r.poses[-1]) and np.array_equal(r.cov, r.covs[-1])


def test_empty_log() -> None:
    r = dead_reckon([], [], 0.4, 0.01, 0.01, pose0=(1, 2, 3))
    assert r.poses.shape == (1, 3) and r.covs.shape == (1, 3, 3)


ENGINES = [
    "numpy",
    pytest.param(
        "numba",
        marks=pytest.mark.skipif(
            importlib.util.find_spec("numba") is None, reason="numba not installed"
        ),
    ),
]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("n", [1, _BLOCK - 1, _BLOCK, _BLOCK + 1, 3 * _BLOCK**2 + 17])
def test_matches_propagate_step_by_step(n: int, engine: str) -> None:
    rng = np.random.default_rng(n)
    dl = 0.02 + 0.01 * rng.standard_normal(n)
    dr = 0.02 + 0.01 * rng.standard_normal(n)
    pose0 = np.array([3.0, -1.0, 0.4])
    cov0 = np.diag([1e-4, 2e-4, 3e-5])
    r = dead_reckon(dl, dr, 0.3, 0.01, 0.02, pose0=pose0, cov0=cov0, engine=engine)
    poses, covs = sequential(dl, dr, 0.3, 0.01, 0.02, pose0, cov0)
    if engine == "numpy":
        assert np.array_equal(r.poses, poses)  # same running sums, same bits
    else:  # libm's sines against numpy's: an ulp here and there
        np.testing.assert_allclose(r.poses, poses, rtol=0, atol=1e-13 * (1 + n * 0.05))
    worst = max(relerr(r.covs[k], covs[k]) for k in range(0, n + 1, max(1, n // 500)))
    assert worst < 1e-12
    if n < 50:  # and the public one-step function agrees
        p, c = pose0, cov0
        for i in range(n):
            p, c = propagate_arc(p, c, dl[i], dr[i], 0.3, 0.01, 0.02)
        assert relerr(r.cov, c) < 1e-13


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("start", [(0.0, 0.0), (1e4, -1e4)])
def test_ten_km_log_far_from_origin(start: tuple[float, float], engine: str) -> None:
    """10 km in 5 cm samples, ending 10 km from where it starts: 1e-9 relative everywhere.

    From the world origin, naive prefix sums happen to survive a straight run; started
    14 km from the origin they lose about nine digits (1e-7 here). Blocked sums do not care.
    """
    rng = np.random.default_rng(7)
    n = 200_000
    ds = 0.05 + 0.002 * rng.standard_normal(n)
    dth = 1e-4 * rng.standard_normal(n)
    b = 0.4
    dl, dr = ds - dth * b / 2, ds + dth * b / 2
    pose0 = np.array([*start, 0.3])
    r = dead_reckon(dl, dr, b, 0.001, 0.0012, pose0=pose0, engine=engine)
    assert np.hypot(*(r.pose[:2] - pose0[:2])) > 9.5e3
    poses, covs = sequential(dl, dr, b, 0.001, 0.0012, pose0, np.zeros((3, 3)))
    idx = np.unique(np.geomspace(1, n, 400).astype(int))
    assert max(relerr(r.covs[k], covs[k]) for k in idx) < 1e-9
    if start != (0.0, 0.0):  # the naive method fails here: the test can fail
        u = arc_covariance(dl, dr, b, 0.001, 0.0012, heading0=poses[:-1, 2])
        naive = _naive_prefix(poses, u)
        assert max(relerr(naive[k], covs[k]) for k in idx) > 1e-8


def _naive_prefix(poses: np.ndarray, u: np.ndarray) -> np.ndarray:
    def t(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
        m = np.zeros((*dx.shape, 3, 3))
        m[..., 0, 0] = m[..., 1, 1] = m[..., 2, 2] = 1.0
        m[..., 0, 2], m[..., 1, 2] = -dy, dx
        return m

    x, y = poses[1:, 0], poses[1:, 1]
    s = np.cumsum(t(-x, -y) @ u @ np.swapaxes(t(-x, -y), -1, -2), axis=0)
    out = t(x, y) @ s @ np.swapaxes(t(x, y), -1, -2)
    return np.concatenate((np.zeros((1, 3, 3)), out))


def test_zero_noise_zero_covariance_exactly() -> None:
    r = dead_reckon([1.0, 2.0], [2.0, 1.0], 0.5)
    assert not np.any(r.covs)


def test_initial_covariance_only_is_path_independent() -> None:
    """Kelly 2.4: the initial-condition response depends on the end points only."""
    cov0 = np.diag([1e-3, 2e-3, 5e-3])
    a = dead_reckon([1.0, 0.5, 2.0], [1.0, 1.5, 2.0], 0.4, cov0=cov0)
    # another path to the same end pose: a closed loop back to the start gives cov0 back
    loop = dead_reckon(
        [2.0, -0.2 * np.pi, 2.0, -0.2 * np.pi], [2.0, 0.2 * np.pi] * 2, 0.4, cov0=cov0
    )
    assert np.allclose(loop.pose[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(loop.cov, cov0, atol=1e-15)
    assert relerr(a.cov, cov0) > 0.1


@pytest.mark.parametrize("seed", range(3))
def test_numba_engine_matches_numpy(seed: int) -> None:
    """Same poses and covariances from both engines, over arcs of every kind."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(seed)
    n = 5000
    ds = rng.normal(0.02, 0.05, n)
    dth = rng.normal(0.0, 0.05, n)
    big = rng.random(n) < 0.05  # some arcs past the series switch, some spot turns
    dth[big] = rng.normal(0.0, 4.0, big.sum())
    ds[rng.random(n) < 0.05] = 0.0
    b = 0.3
    dl, dr = ds - dth * b / 2, ds + dth * b / 2
    cov0 = np.diag([1e-4, 2e-4, 3e-5])
    a = dead_reckon(dl, dr, b, 0.01, 0.02, pose0=(5.0, -2.0, 1.0), cov0=cov0, engine="numpy")
    c = dead_reckon(dl, dr, b, 0.01, 0.02, pose0=(5.0, -2.0, 1.0), cov0=cov0, engine="numba")
    np.testing.assert_allclose(c.poses, a.poses, rtol=0, atol=1e-12)
    assert max(relerr(c.covs[k], a.covs[k]) for k in range(0, n + 1, 7)) < 1e-12
    assert c.covs.shape == a.covs.shape == (n + 1, 3, 3)


def test_unknown_engine() -> None:
    from odokit import OdokitInputError

    with pytest.raises(OdokitInputError, match="`engine` to be one of"):
        dead_reckon([1.0], [1.0], 0.4, 0.01, 0.01, engine="gpu")

"""Exact moments of the wheel-noise model against large seeded simulations."""

from __future__ import annotations

import json

import numpy as np
import pytest

from odokit import OdokitInputError, dead_reckon
from odokit.cli import main
from odokit.core.exact import exact_moments
from odokit.core.montecarlo import simulate
from references import relerr

B = 0.4
# 25 000 runs: a standard deviation's se is sigma / sqrt(2 M) = 0.45 % of it, so the 3 se
# tolerance (1.3 %) still catches a 10 % covariance error (5 % in sd, 11 se); the first-order
# sds are 8-435 se off on these paths, and 0.02 in a correlation is >= 3.2 se
# ((1 - rho^2) / sqrt(M) <= 0.0063)
RUNS = 25_000


def check_against_simulation(
    moves: np.ndarray, k: tuple[float, float], cov0: np.ndarray, partitions: int, seed: int
) -> None:
    """Mean within 3 SE, standard deviations within 3 SE, correlations within 0.02."""
    ex = exact_moments(moves[:, 0], moves[:, 1], B, *k, cov0=cov0)
    sim = simulate(
        moves[:, 0],
        moves[:, 1],
        B,
        *k,
        cov0=cov0,
        runs=RUNS,
        partitions=partitions,
        seed=seed,
        workers=1,
    )
    se = sim.standard_errors()
    assert np.all(np.abs(ex.pose - sim.pose) <= 3 * se["mean"])
    s_ex, s_sim = np.sqrt(np.diag(ex.cov)), np.sqrt(np.diag(sim.cov))
    assert np.all(np.abs(s_ex - s_sim) <= 3 * se["std"])
    r_ex = ex.cov / np.outer(s_ex, s_ex)
    r_sim = sim.cov / np.outer(s_sim, s_sim)
    assert np.abs(r_ex - r_sim).max() <= 0.02


@pytest.mark.parametrize(("k", "partitions"), [(0.05, 200), (0.1, 400), (0.5, 2048)])
@pytest.mark.slow
def test_table7_settings(k: float, partitions: int) -> None:
    """Chong & Kleeman Table 7: L = 15 m, R = 10 m, B = 0.4 m. The simulation needs enough
    partitions that each partition's own heading spread is small (0.06 rad at k = 0.5): the
    partitioned model's own sds (the exact recursion at that many partitions) differ from
    the continuous ones by 0.29 se at k = 0.5, <= 0.05 se at k = 0.05 and 0.1."""
    check_against_simulation(
        np.array([[15.0, 10.0]]), (k, k), np.zeros((3, 3)), partitions, seed=int(k * 1000)
    )


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.slow
def test_random_multi_segment_paths(seed: int) -> None:
    """128 partitions a move: the partitioned model's sds are within 0.06 se, its mean
    within 0.11 se of the continuous model's (the exact recursion at 128 partitions)."""
    rng = np.random.default_rng(seed)
    moves = np.column_stack((rng.uniform(-3, 6, 5), rng.uniform(-3, 6, 5)))
    a = rng.normal(size=(3, 3)) * [0.05, 0.05, 0.1]
    check_against_simulation(moves, (0.05, 0.08), a @ a.T, 128, seed=100 + seed)


def test_small_noise_tends_to_first_order() -> None:
    moves = np.array([[3.0, 1.0], [2.0, 2.5]])
    errs = []
    for k in (1e-2, 1e-3, 3e-4):
        ex = exact_moments(moves[:, 0], moves[:, 1], B, k, 1.5 * k)
        fo = dead_reckon(moves[:, 0], moves[:, 1], B, k, 1.5 * k)
        errs.append(relerr(ex.cov, fo.cov))
        np.testing.assert_allclose(ex.pose[2], fo.pose[2], rtol=1e-12)  # heading unbiased
    # the difference is second order: a factor 100 per decade of k (11 from 1e-3 to 3e-4)
    assert 70 < errs[0] / errs[1] < 130 and 7 < errs[1] / errs[2] < 14
    assert errs[2] < 1e-5


def test_error_estimate_and_convergence() -> None:
    a = exact_moments([15.0], [10.0], B, 0.1, 0.1, levels=16)
    b = exact_moments([15.0], [10.0], B, 0.1, 0.1, levels=20)
    assert relerr(a.cov, b.cov) <= a.error
    assert b.error < 1e-6


def test_bad_levels() -> None:
    with pytest.raises(OdokitInputError, match=r"`levels` in 2\.\.40"):
        exact_moments([1.0], [1.0], B, 0.01, 0.01, levels=0)


def test_cli_exact(capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "predict",
                "--wheel-base",
                "0.4",
                "--k-left",
                "0.1",
                "--k-right",
                "0.1",
                "--move",
                "15,10",
                "--model",
                "exact",
                "--json",
            ]
        )
        == 0
    )
    d = json.loads(capsys.readouterr().out)
    assert d["model"] == "exact" and set(d) == {"pose", "cov", "model"}
    ex = exact_moments([15.0], [10.0], B, 0.1, 0.1)
    assert d["cov"] == ex.cov.tolist()

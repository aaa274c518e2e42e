"""The banana region: coverage of simulated end points (Long et al. 2012 on Table 7)."""

from __future__ import annotations

import numpy as np
import pytest

from odokit import OdokitInputError, dead_reckon
from odokit.core.banana import fit_banana
from odokit.core.exact import exact_moments
from odokit.core.montecarlo import simulate

CHI2_2_95 = -2.0 * np.log(0.05)
MOVES = ([15.0], [10.0])


def in_ellipse(p: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> float:
    e = p - mean[:2]
    return float(np.mean(np.einsum("ni,ij,nj->n", e, np.linalg.inv(cov[:2, :2]), e) <= CHI2_2_95))


@pytest.mark.parametrize("k", [0.05, 0.1])
@pytest.mark.slow
def test_banana_covers_95_percent(k: float) -> None:
    sim = simulate(*MOVES, 0.4, k, k, runs=20_000, partitions=400, seed=7)
    p = sim.samples[:, :2]
    banana = np.mean(fit_banana(*MOVES, 0.4, k, k).contains_95(p))
    assert 0.93 <= banana <= 0.97
    # beside it: the first-order ellipse falls short, the exact-moment ellipse does not
    fo = dead_reckon(*MOVES, 0.4, k, k)
    ex = exact_moments(*MOVES, 0.4, k, k)
    assert in_ellipse(p, fo.pose, fo.cov) < 0.93
    assert abs(in_ellipse(p, ex.pose, ex.cov) - 0.95) < 0.01


def test_matched_banana_has_the_exact_covariance() -> None:
    b = fit_banana(*MOVES, 0.4, 0.05, 0.05)
    ex = exact_moments(*MOVES, 0.4, 0.05, 0.05)
    _, cov = b.cartesian_moments()
    np.testing.assert_allclose(cov, ex.cov, rtol=1e-8, atol=1e-10)


def test_density_integrates_to_one() -> None:
    b = fit_banana(*MOVES, 0.4, 0.05, 0.05, method="first-order")
    xs = np.linspace(-3.5, 3.5, 281)
    gx, gy = np.meshgrid(xs, xs)
    f = b.position_density(np.column_stack((gx.ravel(), gy.ravel())))
    assert f.sum() * (xs[1] - xs[0]) ** 2 == pytest.approx(1.0, abs=2e-3)


def test_large_noise_is_out_of_reach() -> None:
    """k = 0.5: heading std 6.25 rad; the region over-covers (reported, not hidden)."""
    sim = simulate(*MOVES, 0.4, 0.5, 0.5, runs=5000, partitions=4000, seed=3)
    assert np.mean(fit_banana(*MOVES, 0.4, 0.5, 0.5).contains_95(sim.samples[:, :2])) > 0.97


def test_bad_method() -> None:
    with pytest.raises(OdokitInputError, match="`method`"):
        fit_banana(*MOVES, 0.4, 0.05, 0.05, method="second-order")
    with pytest.raises(OdokitInputError, match="heading variance > 0"):
        fit_banana(*MOVES, 0.4)

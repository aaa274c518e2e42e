"""Statistical validation of the first-order model against the simulator (seeded).

Tolerances follow from the sampling distribution: standard errors for means, the Wishart
spread ``sqrt((S_ij^2 + S_ii S_jj) / (M - 1))`` for covariance entries, the binomial
spread for coverages. ``Z = 4.5`` keeps the family-wise false-alarm rate of the ~250
comparisons below 0.2 % (two-sided normal tail 6.8e-6 each); with fixed seeds the outcome
is deterministic anyway.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.stats import chi2

from odokit import classical_predict, dead_reckon
from odokit.core.montecarlo import simulate
from odokit.studies.paper_tables import WHEEL_BASE, settings

Z = 4.5
M = 4000
N = 200
B = WHEEL_BASE
SETTINGS = [s for s in settings() if s.table <= 6]


def gaussian_heading_mean(
    left: float, right: float, kl: float, kr: float, vt0: float
) -> np.ndarray:
    """Exact mean end position of one arc from the origin: the heading error is Gaussian,
    so E[exp(i dtheta(u))] = exp(-Var(u)/2) (not a first-order result). The wheel errors'
    own correlation with the heading adds i Q_st/2 per unit of path (half the partition's
    turn steers its own chord)."""
    ds, a = (left + right) / 2, (right - left) / B
    ql, qr = kl**2 * abs(left), kr**2 * abs(right)
    q_tt, q_st = (ql + qr) / B**2, (qr - ql) / (2 * B)

    def f(u: float, part: int) -> float:
        z = np.exp(1j * a * u - (vt0 + q_tt * u) / 2) * (ds + 0.5j * q_st)
        return float(z.real if part == 0 else z.imag)

    return np.array([quad(f, 0, 1, args=(p,), limit=400, epsabs=1e-14)[0] for p in (0, 1)])


def wishart_ok(sample: np.ndarray, true: np.ndarray, m: int) -> np.ndarray:
    d = np.diag(true)
    se = np.sqrt((true**2 + np.outer(d, d)) / (m - 1))
    return np.abs(sample - true) <= Z * se


def coverage(samples: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> float:
    """Share of end positions inside the 95 % ellipse of (mean, cov) (chi-square, 2 dof)."""
    e = samples[:, :2] - mean[:2]
    nees = np.einsum("ni,ij,nj->n", e, np.linalg.inv(cov[:2, :2]), e)
    return float(np.mean(nees <= chi2.ppf(0.95, 2)))


@pytest.fixture(scope="module")
def sims() -> dict[tuple[int, str], object]:
    return {
        (s.table, s.column): simulate(
            [s.d_left],
            [s.d_right],
            B,
            s.k_left,
            s.k_right,
            cov0=s.cov0,
            runs=M,
            partitions=N,
            seed=100 + i,
            workers=1,
        )
        for i, s in enumerate(SETTINGS)
    }


@pytest.mark.parametrize("s", SETTINGS, ids=lambda s: f"T{s.table}-{s.column}")
@pytest.mark.slow
def test_first_order_covariance_matches_simulation(s, sims) -> None:  # type: ignore[no-untyped-def]
    r = sims[(s.table, s.column)]
    theory = dead_reckon([s.d_left], [s.d_right], B, s.k_left, s.k_right, cov0=s.cov0)
    assert np.all(wishart_ok(r.cov, theory.cov, M))


@pytest.mark.parametrize("s", SETTINGS, ids=lambda s: f"T{s.table}-{s.column}")
def test_mean_matches_simulation(s, sims) -> None:  # type: ignore[no-untyped-def]
    r = sims[(s.table, s.column)]
    se = r.standard_errors()["mean"]
    nominal = dead_reckon([s.d_left], [s.d_right], B).pose
    exact = gaussian_heading_mean(s.d_left, s.d_right, s.k_left, s.k_right, s.var_theta0)
    assert np.all(np.abs(r.pose[:2] - exact) <= Z * se[:2])
    assert abs(r.pose[2] - nominal[2]) <= Z * se[2]  # the heading is unbiased


def test_nominal_mean_is_biased_where_heading_spreads() -> None:
    """Tables 2, 4, 6 column (III): the printed Simul mean y (-2.2e-2) is not the nominal
    -2.2e-3; the Gaussian-heading mean explains it (first order cannot)."""
    s = next(c for c in SETTINGS if (c.table, c.column) == (2, "III"))
    r = simulate(
        [s.d_left], [s.d_right], B, s.k_left, s.k_right, runs=M, partitions=N, seed=7, workers=1
    )
    se = r.standard_errors()["mean"][1]
    nominal = dead_reckon([s.d_left], [s.d_right], B).pose[1]
    exact = gaussian_heading_mean(s.d_left, s.d_right, s.k_left, s.k_right, 0.0)[1]
    assert abs(r.pose[1] - nominal) > 6 * se
    assert abs(r.pose[1] - exact) < Z * se
    assert exact == pytest.approx(-0.0193, abs=0.002)  # the paper's draw: -2.249e-2


@pytest.mark.parametrize("s", SETTINGS, ids=lambda s: f"T{s.table}-{s.column}")
def test_ellipse_coverage_chong_kleeman_yes_classical_no(s, sims) -> None:  # type: ignore[no-untyped-def]
    r = sims[(s.table, s.column)]
    half = Z * np.sqrt(0.95 * 0.05 / M)
    ck = dead_reckon([s.d_left], [s.d_right], B, s.k_left, s.k_right, cov0=s.cov0)
    assert abs(coverage(r.samples, ck.pose, ck.cov) - 0.95) <= half
    cl = classical_predict([s.d_left], [s.d_right], B, s.k_left, s.k_right, cov0=s.cov0)
    assert abs(coverage(r.samples, cl.pose, cl.cov) - 0.95) > half


def test_simulation_converges_to_first_order_as_noise_shrinks() -> None:
    """Table 7's path with k = kL = kR: the deviation of std x from first order, in
    standard errors, falls from many to within sampling error as k shrinks."""
    z = []
    for k in [0.1, 0.03, 0.01, 0.003]:
        r = simulate([15.0], [10.0], B, k, k, runs=M, partitions=N, seed=21, workers=1)
        th = dead_reckon([15.0], [10.0], B, k, k)
        sx, sd = np.sqrt(r.cov[0, 0]), np.sqrt(th.cov[0, 0])
        z.append(abs(sx - sd) / r.standard_errors()["std"][0])
    assert z[0] > 20 and z[-1] < Z
    assert z[0] > z[1] > z[2]  # while the bias dominates; then sampling noise does


def discrete_first_order(
    left: float, right: float, kl: float, kr: float, cov0: np.ndarray, n: int
) -> np.ndarray:
    """First-order covariance of the simulator's own discrete model: n arcs, each with its
    wheel errors lumped (P <- F P F^T + G Q G^T with the arc's Jacobians)."""
    from odokit import arc_jacobians, arc_step

    pose, p = np.zeros(3), cov0
    q = np.diag([kl**2 * abs(left / n), kr**2 * abs(right / n)])
    for _ in range(n):
        f, g = arc_jacobians(pose, left / n, right / n, B)
        p = f @ p @ f.T + g @ q @ g.T
        pose = arc_step(pose, left / n, right / n, B)
    return p


def test_discretization_error_vanishes_as_one_over_n_squared() -> None:
    s = next(c for c in SETTINGS if (c.table, c.column) == (4, "III"))
    cont = dead_reckon([s.d_left], [s.d_right], B, s.k_left, s.k_right, cov0=s.cov0).cov
    err = [
        np.linalg.norm(
            discrete_first_order(s.d_left, s.d_right, s.k_left, s.k_right, s.cov0, n) - cont
        )
        / np.linalg.norm(cont)
        for n in (10, 100, 1000)
    ]
    assert err[0] > 0.01  # 1.25 rad per partition: visible
    assert 80 < err[0] / err[1] < 120 and 80 < err[1] / err[2] < 120  # O(1/n^2)


@pytest.mark.parametrize("n", [10, 100, 1000])
def test_no_dependence_on_partition_count_beyond_discretization(n: int) -> None:
    """The simulation with n partitions matches the first-order moments of its own discrete
    model, which tend to the continuous model's as 1/n^2 (above): nothing else depends on
    the partition count."""
    s = next(c for c in SETTINGS if (c.table, c.column) == (4, "III"))
    r = simulate(
        [s.d_left],
        [s.d_right],
        B,
        s.k_left,
        s.k_right,
        cov0=s.cov0,
        runs=M,
        partitions=n,
        seed=31,
        workers=1,
    )
    disc = discrete_first_order(s.d_left, s.d_right, s.k_left, s.k_right, s.cov0, n)
    assert np.all(wishart_ok(r.cov, disc, M))
    exact = gaussian_heading_mean(s.d_left, s.d_right, s.k_left, s.k_right, s.var_theta0)
    assert np.all(np.abs(r.pose[:2] - exact) <= Z * r.standard_errors()["mean"][:2])

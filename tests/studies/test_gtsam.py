"""odokit's covariance in a GTSAM pose graph (optional extra ``odokit[graph]``).

Frames checked against GTSAM itself (Monte Carlo through ``localCoordinates`` and
``retract``), the whole graph checked on synthetic wheel noise drawn from the model
(consistent by construction, so its NEES must be chi-square), then the figures of
docs/filters.md on the bundled real robot.

Bounds: NEES at keyframes of one gap between fixes are correlated, gaps are close to
independent. Counting each gap as a single sample (full correlation inside it, the
conservative limit: the variance of a mean of correlated values is at most their
variance) with ``G`` gaps, the standard error of the mean NEES is at most
``sqrt(6 / G)`` (chi-square 3: variance 6), of a normalized squared component
``sqrt(2 / G)``, and of the fraction inside the 95 % bound ``sqrt(0.05 * 0.95 / G)``
(binomial). Assertions use 3 of those standard errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odokit import dead_reckon
from odokit.core.error_model import WheelNoise
from odokit.core.relative import between_factor_covariance, body_to_world_covariance
from odokit.core.stats import CHI2_3DOF_95, nees
from odokit.io.optiodom import bundled_set_dirs, read_set
from odokit.studies import factor_graph as fg
from odokit.studies.real_robot import RealRobotStudy, run_study

gtsam = pytest.importorskip("gtsam")

Z = 3.0  # standard errors


def _cov_close(samples: np.ndarray, cov: np.ndarray, z: float = 4.5) -> None:
    m = samples.shape[0]
    emp = np.cov(samples, rowvar=False)
    se = np.sqrt((np.outer(np.diag(cov), np.diag(cov)) + cov**2) / m)
    assert np.all(np.abs(emp - cov) <= z * se), (emp, cov, se)


def test_between_covariance_is_gtsams_tangent() -> None:
    """GTSAM's between error, ``z.localCoordinates(T)``, has the covariance we give it."""
    rng = np.random.default_rng(11)
    z = np.array([0.3, 0.1, 1.2])
    # anisotropic translation, so that the frame matters: x along the first pose's axis
    c = np.array([[1e-5, 1e-6, 2e-6], [1e-6, 1e-6, -5e-7], [2e-6, -5e-7, 5e-6]])
    zp = gtsam.Pose2(*z)
    t = rng.multivariate_normal(z, c, 50_000)
    err = np.array([zp.localCoordinates(gtsam.Pose2(*x)) for x in t])
    _cov_close(err, between_factor_covariance(z, c))
    # and the frame-of-the-first-pose covariance, unrotated, is not it
    emp = np.cov(err, rowvar=False)
    assert abs(emp[0, 0] - c[0, 0]) > 10 * math.sqrt(2 / 50_000) * c[0, 0]


def test_marginal_is_body_frame() -> None:
    """A prior's covariance is in the pose's body frame: world coordinates by rotation."""
    rng = np.random.default_rng(12)
    p = np.array([1.0, -2.0, 2.1])
    cb = np.array([[4e-6, 1e-6, 2e-6], [1e-6, 9e-6, -1e-6], [2e-6, -1e-6, 5e-6]])
    graph = gtsam.NonlinearFactorGraph()
    graph.add(gtsam.PriorFactorPose2(0, gtsam.Pose2(*p), gtsam.noiseModel.Gaussian.Covariance(cb)))
    values = gtsam.Values()
    values.insert(0, gtsam.Pose2(*p))
    np.testing.assert_allclose(gtsam.Marginals(graph, values).marginalCovariance(0), cb, rtol=1e-9)
    pp = gtsam.Pose2(*p)
    d = rng.multivariate_normal(np.zeros(3), cb, 50_000)
    w = np.array([[q.x(), q.y(), q.theta()] for q in (pp.retract(x) for x in d)])
    _cov_close(w, body_to_world_covariance(p, cb))


def _synthetic(seed: int, dl: np.ndarray, dr: np.ndarray, t: np.ndarray, b: float, k: float):
    """NEES at unfixed keyframes of a graph on wheel noise drawn from the model itself."""
    rng = np.random.default_rng(seed)
    truth = dead_reckon(dl, dr, b).poses
    ml = dl + rng.normal(size=dl.shape) * k * np.sqrt(np.abs(dl))  # Chong & Kleeman eq. 4
    mr = dr + rng.normal(size=dr.shape) * k * np.sqrt(np.abs(dr))
    wins = fg.windows(ml, mr, t, b, WheelNoise(k, k), 20)
    sigma = np.array([0.01, 0.01, 0.02])
    fixes = {
        i: (truth[i * 20] + rng.normal(0.0, sigma), np.diag(sigma**2))
        for i in range(0, len(wins) + 1, 10)
    }
    e, c = fg.score(truth, wins, fixes, gt_sigma=np.zeros(3))
    return e, c, math.ceil(len(wins) / 10)


def test_graph_is_consistent_on_noise_from_the_model() -> None:
    run = read_set(bundled_set_dirs("circular")[0]).runs[0]
    robot = read_set(bundled_set_dirs("circular")[0]).robot()
    dl, dr = run.wheel_distances(robot)
    out = [_synthetic(s, dl, dr, run.t, robot.wheel_base, 3e-3) for s in range(30)]
    e = np.concatenate([x[0] for x in out])
    c = np.concatenate([x[1] for x in out])
    g = sum(x[2] for x in out)
    v = nees(e, c)
    assert abs(v.mean() - 3.0) <= Z * math.sqrt(6 / g)
    assert abs(np.mean(v <= CHI2_3DOF_95) - 0.95) <= Z * math.sqrt(0.05 * 0.95 / g)
    comp = np.mean(e**2 / np.diagonal(c, axis1=1, axis2=2), axis=0)
    assert np.all(np.abs(comp - 1.0) <= Z * math.sqrt(2 / g))


@pytest.fixture(scope="module")
def study() -> RealRobotStudy:
    """The calibration every measurement starts from (the same for all: computed once)."""
    return run_study()


@pytest.fixture(scope="module")
def real(study: RealRobotStudy) -> list[fg.GraphResult]:
    return fg.measure(study=study)


def test_real_robot_figures(real: list[fg.GraphResult]) -> None:
    """The figures of docs/filters.md (seeded, deterministic up to the optimizer's tolerance)."""
    ours, const = real
    assert (ours.keyframes, ours.gaps) == (1844, 216)
    assert ours.nees_mean == pytest.approx(3.57, abs=0.02)
    assert ours.inside_95 == pytest.approx(0.917, abs=0.003)
    np.testing.assert_allclose(ours.components, [1.01, 0.70, 1.78], atol=0.01)
    assert const.nees_mean == pytest.approx(2.55, abs=0.02)
    assert const.inside_95 == pytest.approx(0.979, abs=0.003)
    assert const.parameters["q_theta_per_s"] == pytest.approx(5.86e-5, rel=0.02)
    assert const.parameters["q_xy_per_s"] < 1e-12  # the fit's floor: no position term


def test_real_robot_heading_is_overconfident(real: list[fg.GraphResult]) -> None:
    """What the figures say, beyond the sampling error (conservative bounds above)."""
    ours, const = real
    se_comp = math.sqrt(2 / ours.gaps)
    # odokit's position x is consistent; its heading variance is too small
    assert abs(ours.components[0] - 1.0) <= Z * se_comp
    assert ours.components[2] - 1.0 > Z * se_comp
    assert ours.nees_mean - 3.0 > Z * math.sqrt(6 / ours.gaps)
    # the constant, tuned on these runs, matches the heading and is conservative overall
    assert abs(const.components[2] - 1.0) <= Z * se_comp
    assert const.nees_mean < 3.0
    # neither is better calibrated in mean NEES by more than the sampling error
    gap = abs(abs(ours.nees_mean - 3.0) - abs(const.nees_mean - 3.0))
    assert gap <= Z * math.sqrt(6 / ours.gaps)


@pytest.mark.slow
def test_real_robot_with_both_wheels_at_the_fitted_k_right(study: RealRobotStudy) -> None:
    """k_left = k_right = 2.06e-3 (inside the fit's k_left interval): consistent on average.

    Only on average: heading still over (1.34), y conservative (0.72); they cancel.
    """
    k = 0.002062704796354107
    ours, _ = fg.measure(noise=WheelNoise(k, k), study=study)
    assert abs(ours.nees_mean - 3.0) <= Z * math.sqrt(6 / ours.gaps)
    assert abs(ours.inside_95 - 0.95) <= Z * math.sqrt(0.05 * 0.95 / ours.gaps)
    assert ours.nees_mean == pytest.approx(3.03, abs=0.02)
    np.testing.assert_allclose(ours.components, [0.99, 0.72, 1.34], atol=0.01)


@pytest.mark.parametrize(
    ("every", "ours_mean", "ours_inside", "const_mean", "const_inside"),
    [(5.0, 4.43, 0.854, 2.87, 0.948), (20.0, 3.36, 0.909, 2.41, 0.985)],
)
@pytest.mark.slow
def test_real_robot_other_fix_intervals(
    every: float,
    ours_mean: float,
    ours_inside: float,
    const_mean: float,
    const_inside: float,
    study: RealRobotStudy,
) -> None:
    """The other figures of docs/filters.md: fixes every 5 s and every 20 s."""
    ours, const = fg.measure(fix_every=every, study=study)
    assert ours.nees_mean == pytest.approx(ours_mean, abs=0.02)
    assert ours.inside_95 == pytest.approx(ours_inside, abs=0.003)
    assert const.nees_mean == pytest.approx(const_mean, abs=0.02)
    assert const.inside_95 == pytest.approx(const_inside, abs=0.003)
    assert ours.components[2] - 1.0 > Z * math.sqrt(2 / ours.gaps)  # heading over-confident


def test_build_graph_checks_its_input() -> None:
    from odokit.errors import OdokitInputError

    w = fg.windows(
        np.full(4, 0.01), np.full(4, 0.012), np.arange(5) * 0.05, 0.2, WheelNoise(1e-3, 1e-3), 2
    )
    fix = (np.zeros(3), np.eye(3) * 1e-4)
    with pytest.raises(OdokitInputError, match="keyframe 0"):
        fg.build_graph({1: fix}, w)
    with pytest.raises(OdokitInputError, match="Expected 2 `covs`, one per window, got 1"):
        fg.build_graph({0: fix}, w, [np.eye(3)])
    graph, values = fg.build_graph({0: fix}, w)
    assert graph.size() == 3 and values.size() == 3

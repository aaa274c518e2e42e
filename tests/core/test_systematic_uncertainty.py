"""The calibrated parameters' own uncertainty in the covariance (issue 20).

``odokit.core.systematic_uncertainty`` (closed form ``S Sigma_p S^T`` against a Monte
Carlo that draws the parameters, chunked continuation, the consider update), its use in
``dead_reckon``, the robot file's ``[systematic]`` table, and the between-set estimate of
``odokit.calibration.between_sets`` (its interval's coverage on seeded synthetic data).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odokit.core.dead_reckoning import dead_reckon
from odokit.core.kinematics import integrate
from odokit.core.systematic_uncertainty import (
    SystematicUncertainty,
    consider_update,
    systematic_covariance,
)
from odokit.errors import OdokitInputError
from odokit.io.robot_file import read_robot, write_robot
from systematic_setup import NAMES, SIGMA, B, squares_and_arc


def _path() -> tuple[np.ndarray, np.ndarray]:
    """A square of 1 m with spot turns, then an arc: every parameter is felt."""
    return squares_and_arc(4)


def _true_errors(dl: np.ndarray, dr: np.ndarray, draws: np.ndarray) -> np.ndarray:
    """End errors (true minus odometry) when the true parameters differ by ``draws``."""
    odo = integrate(dl, dr, B)[-1]
    out = np.empty((draws.shape[0], 3))
    for i, (el, er, db) in enumerate(draws):
        out[i] = integrate((1.0 + el) * dl, (1.0 + er) * dr, B + db)[-1] - odo
    return out


def _agree(mc: np.ndarray, pred: np.ndarray, n: int) -> None:
    """Sample covariance ``mc`` of ``n`` draws against ``pred``, entry by entry: within 4
    sampling sd, ``sqrt((P_ii P_jj + P_ij^2) / n)``, plus 0.1 % for the first order."""
    for i in range(3):
        for j in range(i, 3):
            se = math.sqrt((pred[i, i] * pred[j, j] + pred[i, j] ** 2) / n)
            tol = 4.0 * se + 1e-3 * math.sqrt(pred[i, i] * pred[j, j])
            assert abs(mc[i, j] - pred[i, j]) < tol, (i, j, mc[i, j], pred[i, j])


def test_closed_form_matches_monte_carlo_of_the_parameters() -> None:
    dl, dr = _path()
    u = SystematicUncertainty(NAMES, SIGMA)
    pred = systematic_covariance(dl, dr, B, u)[-1]
    n = 4000
    draws = np.random.default_rng(20).multivariate_normal(np.zeros(3), SIGMA, size=n)
    _agree(np.cov(_true_errors(dl, dr, draws).T), pred, n)
    # and the heading sd is what a wheel-base error of 0.6 mm gives over the turns:
    # -(dtheta / B) dB summed, with the scales' part on top
    assert math.sqrt(pred[2, 2]) > 0.6e-3 / B * (2 * math.pi)


def test_dead_reckon_adds_it_with_every_engine_and_in_chunks() -> None:
    dl, dr = _path()
    u = SystematicUncertainty(NAMES, SIGMA)
    plain = dead_reckon(dl, dr, B, 1e-3, 2e-3, engine="numpy")
    extra = systematic_covariance(dl, dr, B, u)
    for engine in ("numpy", "auto"):
        r = dead_reckon(dl, dr, B, 1e-3, 2e-3, systematic=u, engine=engine)
        np.testing.assert_allclose(r.covs, plain.covs + extra, rtol=1e-10, atol=1e-18)
        assert r.sensitivity is not None and r.sensitivity.shape == (dl.size + 1, 3, 3)
    a = dead_reckon(dl[:333], dr[:333], B, 1e-3, 2e-3, systematic=u)
    b = dead_reckon(
        dl[333:], dr[333:], B, 1e-3, 2e-3, pose0=a.pose, cov0=a.random_cov,
        systematic=u, sensitivity0=a.sensitivity[-1],
    )  # fmt: skip
    whole = dead_reckon(dl, dr, B, 1e-3, 2e-3, systematic=u)
    np.testing.assert_allclose(b.cov, whole.cov, rtol=1e-10)
    np.testing.assert_allclose(a.random_cov, plain.covs[333], rtol=1e-8, atol=1e-16)


def test_consider_update_is_the_joseph_form_and_honest_in_monte_carlo() -> None:
    dl, dr = _path()
    u = SystematicUncertainty(NAMES, SIGMA)
    half = dl.size // 2
    r1 = dead_reckon(dl[:half], dr[:half], B, systematic=u)
    rfix = np.diag([1e-4, 1e-4, 4e-4])
    s = r1.sensitivity[-1]
    z = r1.pose + np.array([0.003, -0.002, 0.01])
    x, pr, s_new = consider_update(r1.pose, r1.random_cov, s, u, z, rfix)
    p = r1.cov
    k = p @ np.linalg.inv(p + rfix)
    joseph = (np.eye(3) - k) @ p @ (np.eye(3) - k).T + k @ rfix @ k.T
    np.testing.assert_allclose(pr + s_new @ SIGMA @ s_new.T, joseph, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(x, r1.pose + k @ (z - r1.pose), rtol=1e-12)
    # Monte Carlo: parameters drawn, the fix's noise drawn, propagate -> fix -> propagate
    x, pr, s_new = consider_update(r1.pose, r1.random_cov, s, u, r1.pose, rfix)
    r2 = dead_reckon(dl[half:], dr[half:], B, pose0=x, cov0=pr, systematic=u, sensitivity0=s_new)
    n = 3000
    rng = np.random.default_rng(7)
    draws = rng.multivariate_normal(np.zeros(3), SIGMA, size=n)
    odo = integrate(dl[:half], dr[:half], B)
    e_end = np.empty((n, 3))
    for i, (el, er, db) in enumerate(draws):
        true = integrate((1 + el) * dl, (1 + er) * dr, B + db)
        zi = true[half] + rng.multivariate_normal(np.zeros(3), rfix)
        xi, _, _ = consider_update(odo[-1], r1.random_cov, s, u, zi, rfix)
        est = integrate(dl[half:], dr[half:], B, xi)[-1]
        e_end[i] = true[-1] - est
    _agree(np.cov(e_end.T), r2.cov, n)
    # the fix halved the error: without it the end covariance is the dead-reckoned one
    assert r2.cov[2, 2] < 0.5 * dead_reckon(dl, dr, B, systematic=u).cov[2, 2]


def test_robot_file_round_trip(tmp_path) -> None:
    from odokit.core.error_model import WheelNoise
    from odokit.core.robot import DiffDrive

    robot = DiffDrive(0.2, 0.084, 0.084, 2796.8)
    between = 0.5 * SIGMA
    u = SystematicUncertainty(NAMES, SIGMA, between, sets=15)
    path = write_robot(tmp_path / "r.toml", robot, WheelNoise(1e-3, 2e-3), systematic=u)
    rf = read_robot(path)
    assert rf.systematic is not None
    assert rf.systematic.names == NAMES and rf.systematic.sets == 15
    np.testing.assert_array_equal(rf.systematic.cov, SIGMA)
    np.testing.assert_array_equal(rf.systematic.between, between)
    assert rf.noise == WheelNoise(1e-3, 2e-3)
    # a file without the table reads as before
    plain = write_robot(tmp_path / "p.toml", robot, WheelNoise(1e-3, 2e-3))
    assert read_robot(plain).systematic is None


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ('parameters = ["wheel_base"]\ncov = [[1e-6, 0.0]]', "systematic.cov"),
        ('parameters = ["wheel_base"]\ncov = [[-1e-6]]', "`cov`"),
        ('parameters = ["track"]\ncov = [[1e-6]]', "`names`"),
        ('parameters = ["wheel_base"]\ncov = [[true]]', "systematic.cov"),
        ('parameters = ["wheel_base"]\ncovariance = [[1e-6]]', "'covariance'"),
        ('parameters = ["wheel_base"]\ncov = [[1e-6]]\nbetween = [[4e-6]]', "`between`"),
        ('parameters = ["wheel_base"]\ncov = [[1e-6]]\nsets = 1.5', "systematic.sets"),
        ('parameters = "wheel_base"\ncov = [[1e-6]]', "systematic.parameters"),
    ],
)
def test_robot_file_bad_systematic_table_names_the_field(tmp_path, table, field) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\n"
        f"ticks_per_rev = 2796.8\n\n[systematic]\n{table}\n"
    )
    with pytest.raises(OdokitInputError, match=field.replace("[", r"\[")) as exc:
        read_robot(p)
    assert str(p) in str(exc.value)


def test_bad_arguments_name_themselves() -> None:
    with pytest.raises(OdokitInputError, match="`names`"):
        SystematicUncertainty(("wheel_base", "wheel_base"), np.eye(2))
    with pytest.raises(OdokitInputError, match="`cov`"):
        SystematicUncertainty(("wheel_base",), np.eye(2))
    with pytest.raises(OdokitInputError, match="`cov`"):
        SystematicUncertainty(("left_scale", "right_scale"), [[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(OdokitInputError, match="`sets`"):
        SystematicUncertainty(("wheel_base",), [[1e-6]], sets=0)
    with pytest.raises(OdokitInputError, match="`systematic`"):
        dead_reckon([0.1], [0.1], B, systematic=np.eye(3))  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="`sensitivity0`"):
        dead_reckon([0.1], [0.1], B, sensitivity0=np.zeros((3, 3)))
    u = SystematicUncertainty(NAMES, SIGMA)
    with pytest.raises(OdokitInputError, match="`sensitivity0`"):
        dead_reckon([0.1], [0.1], B, systematic=u, sensitivity0=np.zeros((3, 2)))


def test_between_set_intervals_cover_the_truth_on_synthetic_sets() -> None:
    """200 seeded data sets of 10 sets each, per-set estimates with their own within-set
    covariances (a factor of 4 apart) around set geometries drawn from a known between-set
    covariance: each parameter's 95 % interval of the mean and of the between-set sd
    (Q-profile) covers the truth in 90-99 % of them, and a new set's geometry falls in its
    predicted 95 % interval (c_m (Sigma_b + V)) as often. (The end-to-end version from simulated
    runs is research/between_sets/synthetic.py.)"""
    from odokit.calibration.between_sets import between_set_moments, predictive_inflation

    mu = np.array([5e-4, -3e-4, 1e-3])
    sd_b = np.array([3e-4, 3e-4, 0.6e-3])
    sigma_b = np.array([[1.0, 0.8, 0.0], [0.8, 1.0, 0.0], [0.0, 0.0, 1.0]]) * np.outer(sd_b, sd_b)
    m, n_data = 10, 200
    cover = {"mean": np.zeros(3), "sd": np.zeros(3), "new": np.zeros(3)}
    for d in range(n_data):
        rng = np.random.default_rng([20, d])
        w = np.array([np.diag([2e-4, 2e-4, 2e-4]) ** 2 * f for f in rng.uniform(0.5, 2.0, m)])
        theta = np.array(
            [rng.multivariate_normal(mu, sigma_b) + rng.multivariate_normal(np.zeros(3), wi)
             for wi in w]
        )  # fmt: skip
        _, sb, v, iv = between_set_moments(theta, w)
        for j, name in enumerate(NAMES):
            cover["mean"][j] += iv[name]["mean"][1] <= mu[j] <= iv[name]["mean"][2]
            cover["sd"][j] += iv[name]["sd"][1] <= sd_b[j] <= iv[name]["sd"][2]
        # the robot's geometry is the GLS combination (derivation 5); a new set vs it
        info = np.array([np.linalg.inv(wi) for wi in w])
        pooled = np.linalg.solve(info.sum(0), np.einsum("mij,mj->i", info, theta))
        new = rng.multivariate_normal(mu, sigma_b) - pooled
        c = predictive_inflation(m)  # derivation 6b: without it 89-92 %
        cover["new"] += np.abs(new) <= 1.96 * np.sqrt(np.diag(c * (sb + v)))
        assert np.all(np.linalg.eigvalsh(sb) >= -1e-20)
    for k, c in cover.items():
        share = c / n_data
        assert np.all((share >= 0.90) & (share <= 0.99)), (k, share)


def test_between_sets_bad_input_names_the_argument() -> None:
    from odokit.calibration.between_sets import between_set_moments, fit_between_sets
    from odokit.core.robot import DiffDrive

    with pytest.raises(OdokitInputError, match="`thetas`"):
        between_set_moments(np.zeros((4, 2)), np.zeros((4, 3, 3)))
    with pytest.raises(OdokitInputError, match="at least 2 sets"):
        between_set_moments(np.zeros((1, 3)), np.zeros((1, 3, 3)))
    with pytest.raises(OdokitInputError, match="`runs_by_set`"):
        fit_between_sets([], DiffDrive(0.2, 0.084, 0.084, 2796.8))  # type: ignore[arg-type]


def test_between_sets_takes_the_per_set_calibrations_it_is_given() -> None:
    """``calibrations=`` (calibrate robot's, one per set for every fold) gives the result
    the fit computes itself from the same start; a mapping that lacks a set is refused."""
    from odokit.calibration.between_sets import fit_between_sets
    from odokit.calibration.trajectory import calibrate_trajectory
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import bundled_set_dirs, read_set

    sets = [read_set(d) for d in bundled_set_dirs("circular")[:3]]
    runs = {s.set_id: list(s.runs) for s in sets}
    robot = DiffDrive(0.2, 0.084, 0.084, 2796.8)
    own = {n: calibrate_trajectory(r, robot, window=40) for n, r in runs.items()}
    given = fit_between_sets(runs, robot, calibrations=own)
    computed = fit_between_sets(runs, robot)
    np.testing.assert_array_equal(given.between, computed.between)
    np.testing.assert_array_equal(given.mean, computed.mean)
    with pytest.raises(OdokitInputError, match="`calibrations`"):
        fit_between_sets(runs, robot, calibrations=dict(list(own.items())[:2]))

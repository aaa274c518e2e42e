"""The standstill error-model fit: joint covariance by Monte Carlo, gradient, recovery of
known parameters from synthetic runs, bad input, and a real-data smoke test."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace

import numpy as np
import pytest

from odokit.calibration.error_fit import _blocks as blocks
from odokit.calibration.error_fit import _likelihood as lik
from odokit.calibration.error_fit import end_error, end_prediction, fit_error_model
from odokit.core.error_model import SlipNoise, WheelNoise
from odokit.core.kelly import Trajectory, propagate, transition_matrix
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

ROBOT = DiffDrive(0.2, 0.084, 0.084, 2796.8)
DT = 0.05  # s, 20 Hz
TRUTH = {
    "k_left": 8e-3, "k_right": 1.2e-2, "along": 0.0, "turn_along": 0.0,
    "turn_heading": 3e-2, "gt_pos": 5e-4, "gt_head": 3e-3,
}  # fmt: skip


@dataclass(frozen=True)
class SyntheticRun:
    """A run with ground truth (the calibration.runs protocol)."""

    t: np.ndarray
    gt: np.ndarray
    ticks_left: np.ndarray
    ticks_right: np.ndarray


def _line(length: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    n = max(1, round(abs(length) / 0.01))
    return np.full(n, length / n), np.full(n, length / n)


def _arc(radius: float, angle: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Arc of ``radius`` (0: spot turn) turning ``angle``; 1 rad/s or 0.2 m/s."""
    n = max(1, round(max(abs(angle) / 0.05, abs(radius * angle) / 0.01)))
    ds, dth = radius * abs(angle) / n, angle / n
    return np.full(n, ds - dth * b / 2), np.full(n, ds + dth * b / 2)


def path(
    kind: str, b: float = ROBOT.wheel_base, stops: int = 1, size: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Nominal wheel distances of a path ending with a standstill of 12 samples; ``stops``
    > 1 puts further standstills between the path's pieces."""
    pieces = {
        "line": [_line(1.5 * size, b)],
        "turn": [_arc(0.0, 2 * math.pi, b)],
        "circle": [_arc(0.5 * size, -2 * math.pi, b)],
        "square": [p for _ in range(4) for p in (_line(size, b), _arc(0.0, math.pi / 2, b))],
        "mixed": [
            _line(1.0, b),
            _arc(0.0, math.pi / 2, b),
            _arc(0.5, 2.0, b),
            _arc(0.0, -math.pi, b),
        ],
    }[kind]
    stop = (np.zeros(12), np.zeros(12))
    every = max(1, len(pieces) // stops) if stops > 1 else len(pieces) + 1
    out = []
    for i, p in enumerate(pieces):
        out.append(p)
        if (i + 1) % every == 0 and i + 1 < len(pieces):
            out.append(stop)
    out.append(stop)
    return np.concatenate([p[0] for p in out]), np.concatenate([p[1] for p in out])


def integrate_many(dl: np.ndarray, dr: np.ndarray, b: float) -> np.ndarray:
    """Exact-arc dead reckoning of many wheel logs, (R, N) -> (R, N + 1, 3)."""
    ds, dth = 0.5 * (dl + dr), (dr - dl) / b
    z = np.zeros((dl.shape[0], 1))
    th = np.concatenate([z, np.cumsum(dth, axis=1)], axis=1)
    chord = ds * np.sinc(dth / (2 * math.pi))
    mid = th[:, :-1] + 0.5 * dth
    x = np.concatenate([z, np.cumsum(chord * np.cos(mid), axis=1)], axis=1)
    y = np.concatenate([z, np.cumsum(chord * np.sin(mid), axis=1)], axis=1)
    return np.stack([x, y, th], axis=-1)


def true_wheels(
    dl: np.ndarray,
    dr: np.ndarray,
    truth: dict[str, float],
    reps: int,
    rng: np.random.Generator,
    b: float = ROBOT.wheel_base,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample true wheel distances: eq. 4 wheel noise, and the slip terms' distance
    and heading errors ``e_s, e_th`` as wheel errors ``e_s -/+ B e_th / 2``."""
    z = rng.standard_normal((4, reps, dl.size))
    ds, dth = 0.5 * np.abs(dl + dr), np.abs(dr - dl) / b
    e_s = np.sqrt(truth["along"] ** 2 * ds + truth["turn_along"] ** 2 * dth) * z[2]
    e_th = truth["turn_heading"] * np.sqrt(dth) * z[3]
    tl = dl + truth["k_left"] * np.sqrt(np.abs(dl)) * z[0] + e_s - 0.5 * b * e_th
    tr = dr + truth["k_right"] * np.sqrt(np.abs(dr)) * z[1] + e_s + 0.5 * b * e_th
    return tl, tr


def draw_runs(
    kind: str,
    truth: dict[str, float],
    reps: int,
    rng: np.random.Generator,
    stops: int = 1,
    size: float = 1.0,
) -> list[SyntheticRun]:
    """``reps`` runs of one path: odometry reads the nominal ticks, the robot moves by the
    noisy wheels, the GT sees it with white noise, relative to its own first sample."""
    dl, dr = path(kind, stops=stops, size=size)
    tl, tr = true_wheels(dl, dr, truth, reps, rng)
    true = integrate_many(tl, tr, ROBOT.wheel_base)
    noise = rng.standard_normal(true.shape) * np.array([truth["gt_pos"]] * 2 + [truth["gt_head"]])
    m = true + noise
    d = m - m[:, :1]  # GT relative to its first sample: R(-theta_0) (p - p_0), theta - theta_0
    c, s = np.cos(m[:, :1, 2]), np.sin(m[:, :1, 2])
    gt = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], d[..., 2]], -1)
    t = np.arange(dl.size + 1) * DT
    ticks = dl / ROBOT.left_distance_per_tick, dr / ROBOT.right_distance_per_tick
    return [SyntheticRun(t, g, *ticks) for g in gt]


def synthetic_runs(
    truth: dict[str, float],
    reps: int,
    seed: int,
    kinds: tuple[str, ...] = ("line", "turn", "circle", "square"),
    size: float = 1.0,
) -> list[SyntheticRun]:
    """``reps`` runs of each path ``kinds`` (lengths scaled by ``size``), seeded."""
    rng = np.random.default_rng(seed)
    return [r for k in kinds for r in draw_runs(k, truth, reps, rng, size=size)]


# ------------------------------------------------------------------ derivation 1 by Monte Carlo
def test_joint_covariance_matches_monte_carlo() -> None:
    """Cov(e(s), e(t)) = P(s) Phi(t, s)^T at four standstills of a mixed path, all five robot
    sources at once, against 6000 exact-arc Monte Carlo runs. Every element's z uses the
    normal-theory standard error of a sample covariance, sqrt((S_ij^2 + S_ii S_jj) / (R - 1));
    78 distinct elements, so |z| < 4.2 fails by chance with probability ~0.2 %. The naive
    ``P(min(s, t))`` (no Phi) must fail: the check has power."""
    truth = {
        "k_left": 2e-3,
        "k_right": 1.5e-3,
        "along": 1e-3,
        "turn_along": 2e-3,
        "turn_heading": 5e-3,
    }
    dl, dr = path("mixed", stops=4)
    run = SyntheticRun(
        np.arange(dl.size + 1) * DT,
        np.zeros((dl.size + 1, 3)),
        dl / ROBOT.left_distance_per_tick,
        dr / ROBOT.right_distance_per_tick,
    )
    odo = Trajectory.from_wheels(dl, dr, ROBOT.wheel_base).poses
    run = replace(run, gt=odo)  # the GT at rest where the odometry is: standstills found
    b = blocks.build_block(run, ROBOT)
    assert b.idx.size == 4
    model = sum(truth[k] ** 2 * b.units[k] for k in truth)
    reps = 6000
    tl, tr = true_wheels(dl, dr, truth, reps, np.random.default_rng(1))
    e = (integrate_many(tl, tr, ROBOT.wheel_base)[:, b.idx] - odo[b.idx]).reshape(reps, -1)
    emp = np.cov(e, rowvar=False)
    d2 = np.diag(emp)
    se = np.sqrt((emp**2 + np.outer(d2, d2)) / (reps - 1))
    covs = propagate(
        Trajectory.from_wheels(dl, dr, ROBOT.wheel_base),
        WheelNoise(truth["k_left"], truth["k_right"])
        + SlipNoise(truth["along"], truth["turn_along"], truth["turn_heading"]),
    ).covs
    naive = np.block([[covs[b.idx[min(i, j)]] for j in range(4)] for i in range(4)])
    assert np.max(np.abs(emp - model) / se) < 4.2
    assert np.max(np.abs(emp - naive) / se) > 20.0
    np.testing.assert_allclose(
        np.diag(model)[[2, 5, 8, 11]], np.diag(naive)[[2, 5, 8, 11]], rtol=1e-9
    )


# ------------------------------------------------------------------ derivation 6: deviance
def test_deviance_matches_the_dense_formula() -> None:
    """The per-run, Woodbury form (6e) of -2 log L against the dense n x n formula (6a, 6b)
    with the GLS estimate of the fixed effects, a calibration term coupling all runs."""
    runs = synthetic_runs(TRUTH, 2, seed=4)
    bl = [blocks.build_block(r, ROBOT) for r in runs]
    cal = np.diag([1e-3, 1.5e-3, 2e-3]) ** 2
    data = lik.stack(bl, cal)
    model = lik.Model(blocks.VARIANCE_TERMS, ("lever_x", "lever_y"))
    var = {k: (0.5 + 0.1 * i) * lik.SCALE[k] ** 2 for i, k in enumerate(blocks.VARIANCE_TERMS)}
    dev, beta, _, _ = lik.deviance(data, model, var)
    n = sum(b.size for b in bl)
    v, o = np.zeros((n, n)), 0
    for b in bl:
        v[o : o + b.size, o : o + b.size] = sum(var[k] * b.units[k] for k in var)
        o += b.size
    j = np.concatenate([b.jsys for b in bl])
    v += j @ cal @ j.T + 1e-14 * np.eye(n)
    y = np.concatenate([b.y for b in bl])
    x = np.concatenate([b.x for b in bl])[:, 1:]
    vi = np.linalg.inv(v)
    b_gls = np.linalg.solve(x.T @ vi @ x, x.T @ vi @ y)
    r = y - x @ b_gls
    ref = np.linalg.slogdet(v)[1] + r @ vi @ r + n * math.log(2 * math.pi)
    for k, (ss, dof) in zip(("gt_pos", "gt_head"), data.scatter, strict=True):
        ref += dof * math.log(2 * math.pi * var[k]) + ss / var[k]
    np.testing.assert_allclose(beta, b_gls, rtol=1e-7)
    assert dev == pytest.approx(ref, rel=1e-10)


# ------------------------------------------------------------------ derivation 6: gradient
def test_gradient_matches_finite_differences() -> None:
    """The analytic gradient (6c, 6d, Woodbury 6f) against central differences, with fixed
    effects profiled and a calibration term coupling all runs."""
    runs = synthetic_runs(TRUTH, 2, seed=3)
    bl = [blocks.build_block(r, ROBOT) for r in runs]
    bl = [replace(b, units={**b.units, "tau": b.units["tau"] + 1e-4 * np.eye(b.size)}) for b in bl]
    data = lik.stack(bl, np.diag([1e-3, 1.5e-3, 2e-3]) ** 2)
    model = lik.Model(blocks.VARIANCE_TERMS, ("lever_x", "lever_y"), offset={"mu_tau": 0.01})
    var = {k: (0.5 + 0.1 * i) * lik.SCALE[k] ** 2 for i, k in enumerate(blocks.VARIANCE_TERMS)}
    _, _, _, g = lik.deviance(data, model, var, grad=True)
    assert g is not None
    for j, k in enumerate(model.free):
        h = 1e-4 * var[k]
        up = lik.deviance(data, model, {**var, k: var[k] + h})[0]
        dn = lik.deviance(data, model, {**var, k: var[k] - h})[0]
        fd = (up - dn) / (2 * h)
        assert abs(g[j] - fd) <= 1e-5 * max(abs(fd), 1e-3 * abs(g).max()), k


def test_fit_is_a_stationary_point() -> None:
    """Fisher scoring ends where the KKT conditions hold: the gradient of -2 log L (per unit
    of log variance) vanishes to 1e-4 for every interior variance and is >= 0 at a bound;
    the deviance is not lowered by L-BFGS-B started there."""
    from odokit.calibration.error_fit import _optimize as opt

    runs = synthetic_runs(TRUTH, 3, seed=9)
    data = lik.stack([blocks.build_block(r, ROBOT) for r in runs], None)
    model = lik.Model(("k_left", "k_right", "along", "turn_heading", "gt_pos", "gt_head"))
    best = opt.fit(data, model)
    _, _, _, g = lik.deviance(data, model, best.var, grad=True)
    assert g is not None
    for gj, k in zip(g, model.free, strict=True):
        v = best.var[k]
        if v > 1e-12:
            assert abs(gj * v) < 1e-4, k
        else:
            assert gj >= 0.0, k
    lb = np.zeros(len(model.free))
    lb[-2:] = 1e-16
    _, dev_lbfgsb = opt._lbfgsb(data, model, np.array([best.var[k] for k in model.free]), lb)
    assert dev_lbfgsb >= best.deviance - 1e-6


# ------------------------------------------------------------------ recovery of known parameters
@pytest.fixture(scope="module")
def synthetic_fit() -> tuple[object, list[SyntheticRun]]:
    runs = synthetic_runs(TRUTH, 10, seed=11)
    terms = ("k_left", "k_right", "turn_heading", "gt_pos", "gt_head")
    return fit_error_model(runs, ROBOT, terms=terms, select=False), runs


def test_fit_recovers_known_parameters(synthetic_fit: tuple[object, list[SyntheticRun]]) -> None:
    """40 runs (lines, spot turns, circles, squares; end heading sd 0.1-0.17 rad): every
    estimate within its own 95 % interval's width of the truth (about 4 standard errors),
    and the intervals contain the estimates."""
    fit, runs = synthetic_fit
    assert fit.n_obs == 3 * len(runs)  # one standstill per run
    assert set(fit.parameters) == {"k_left", "k_right", "turn_heading", "gt_pos", "gt_head"}
    for k, est in fit.parameters.items():
        lo, hi = fit.intervals[k]
        assert lo < est < hi, k
        assert abs(est - TRUTH[k]) < hi - lo, (k, est, TRUTH[k], lo, hi)
    assert fit.gt_sigma == (fit.parameters["gt_pos"], fit.parameters["gt_head"])
    assert fit.noise.parameters()["turn_heading"] == fit.parameters["turn_heading"]
    assert fit.start_clock == (0.0, 0.0) and fit.lever_arm == (0.0, 0.0)


def test_a_fit_without_intervals_has_the_same_estimates(
    synthetic_fit: tuple[object, list[SyntheticRun]],
) -> None:
    """``intervals=False`` (the cross-validation's folds) skips only the profile intervals."""
    fit, runs = synthetic_fit
    terms = ("k_left", "k_right", "turn_heading", "gt_pos", "gt_head")
    bare = fit_error_model(runs, ROBOT, terms=terms, select=False, intervals=False)
    assert bare.intervals == {} and fit.intervals
    assert bare.parameters == fit.parameters and bare.deviance == fit.deviance
    assert bare.noise == fit.noise and bare.terms == fit.terms


def test_end_prediction_is_the_propagated_covariance(
    synthetic_fit: tuple[object, list[SyntheticRun]],
) -> None:
    """At a run's end: the fitted model propagated by Kelly's engine plus the GT noise at
    the end and (through Phi(T, 0)) at the origin; zero mean without fixed effects."""
    fit, runs = synthetic_fit
    run = runs[-1]
    mean, cov = end_prediction(fit, run, ROBOT)
    dl, dr = ROBOT.wheel_distances(run.ticks_left, run.ticks_right)
    traj = Trajectory.from_wheels(dl, dr, ROBOT.wheel_base)
    robot_part = propagate(traj, fit.noise).covs[-1]
    n = np.diag([fit.gt_sigma[0] ** 2] * 2 + [fit.gt_sigma[1] ** 2])
    ph = transition_matrix(traj.poses[-1], traj.poses[0])  # Kelly's Phi(T, 0)
    np.testing.assert_allclose(cov, robot_part + n + ph @ n @ ph.T, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(mean, np.zeros(3))
    e = end_error(run, ROBOT)
    np.testing.assert_allclose(e, run.gt[-1] - traj.poses[-1], atol=1e-12)


def test_selection_follows_the_protocol() -> None:
    """Forward selection on synthetic runs with a strong heading slip and no nuisance
    effect: the base W + N first, then nuisance candidates, then turn_heading enters; every
    row's AIC and BIC follow from its deviance."""
    runs = synthetic_runs(TRUTH, 6, seed=5)
    fit = fit_error_model(runs, ROBOT)
    rows = fit.selection
    assert rows[0].added is None and rows[0].terms == ("k_left", "k_right", "gt_pos", "gt_head")
    assert [r.added for r in rows[1:4]] == ["tau", "mu_tau", "lever"]
    assert "turn_heading" in fit.terms and "turn_heading" in [r.added for r in rows if r.accepted]
    for r in rows:
        assert r.aic == pytest.approx(r.deviance + 2 * r.n_params)
        assert r.bic == pytest.approx(r.deviance + r.n_params * math.log(fit.n_obs))
    th = next(r for r in rows if r.added == "turn_heading" and r.accepted)
    assert th.p == pytest.approx(0.5 * math.erfc(math.sqrt(th.lr / 2)), rel=1e-9)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"runs": "runs"}, "runs"),
        ({"runs": []}, "runs"),
        ({"runs": [object()]}, "runs[0]"),
        ({"robot": 0.2}, "robot"),
        ({"kinds": ["line"]}, "kinds"),
        ({"groups": "abc"}, "groups"),
        ({"terms": ("k_left", "wheel")}, "terms"),
        ({"terms": ("mu_tau",)}, "terms"),
        ({"terms": ("k_left", "k_left")}, "terms"),
        ({"select": "yes"}, "select"),
        ({"calibration_cov": -np.eye(3)}, "calibration_cov"),
        ({"calibration_cov": np.eye(2)}, "calibration_cov"),
        ({"alpha": 1.5}, "alpha"),
        ({"alpha": True}, "alpha"),
        ({"intervals": "no"}, "intervals"),
    ],
)
def test_bad_input_names_the_argument(kwargs: dict[str, object], name: str) -> None:
    runs = synthetic_runs(TRUTH, 1, seed=0, kinds=("line", "turn"))
    args: dict[str, object] = {"runs": runs, "robot": ROBOT, **kwargs}
    with pytest.raises(OdokitInputError, match=f"`{re.escape(name)}"):
        fit_error_model(args.pop("runs"), args.pop("robot"), **args)  # type: ignore[arg-type]


def test_bad_input_to_end_prediction() -> None:
    run = synthetic_runs(TRUTH, 1, seed=0, kinds=("line",))[0]
    with pytest.raises(OdokitInputError, match="`fit`"):
        end_prediction(object(), run, ROBOT)  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="`run"):
        end_error(object(), ROBOT)  # type: ignore[arg-type]


# ------------------------------------------------------------------ the bundled December runs
def test_bundled_december_runs() -> None:
    """All 62 bundled runs with the nominal robot: the protocol's selection and profile
    intervals end to end; the GT noise is pinned by the scatter at rest (0.27 mm, 2.5 mrad)."""
    from odokit.io.optiodom import bundled_set_dirs, read_set

    sets = [read_set(d) for d in bundled_set_dirs()]
    runs = [r for s in sets for r in s.runs]
    fit = fit_error_model(runs, sets[0].robot(), kinds=[s.kind for s in sets for _ in s.runs])
    assert len(runs) == 62 and fit.n_obs == 186
    assert fit.gt_sigma[0] == pytest.approx(2.74e-4, rel=0.02)
    assert fit.gt_sigma[1] == pytest.approx(2.48e-3, rel=0.02)
    for k, (lo, hi) in fit.intervals.items():
        assert lo <= fit.parameters[k] <= hi, k
    assert {r["kind"] for r in fit.runs} == {"square", "circular", "ivanjko"}

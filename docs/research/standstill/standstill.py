"""Standstill-anchored whole-trajectory likelihood for wheeled odometry (issue 12, attempt b).

Idea
----
While the robot stands still (both wheels' ticks zero for >= 5 consecutive samples and the
ground truth (GT) not moving), its pose is constant, so ``e(t_k) = gt(t_k) - odo(t_k)``
at such a point does not depend on how the GT and encoder clocks are aligned. All
standstill points of a run (the midpoint of each standstill interval) are compared jointly.

Notation. Pose ``p = (x, y, theta)``; error = GT minus odometry, heading wrapped to
``(-pi, pi]``. ``Phi(t, s) = [[1, 0, -(y_t - y_s)], [0, 1, x_t - x_s], [0, 0, 1]]``
(Kelly's transition matrix; odometry's positions). Relative parameters
``delta = (dD_L / D_L, dD_R / D_R, dB / B)``.

Derivations
-----------
1. Cross-covariance of the errors at two points (``s <= t``). To first order the error
   obeys ``e(t) = Phi(t, s) e(s) + w(s, t)`` where ``w(s, t) = sum_{s < i <= t} Phi(t, i)
   G_i u_i`` collects the input errors ``u_i`` of the samples after ``s``. For independent
   per-sample input errors (every Kelly density source: eq. 4 wheel noise, heading noise
   per radian, distance noise per metre) ``w(s, t)`` is independent of ``e(s)``, so
   ``Cov(e(t), e(s)) = Phi(t, s) P(s)`` and ``Cov(e(s), e(t)) = P(s) Phi(t, s)^T``, with
   ``P(s)`` the covariance history of :func:`odokit.covariance.kelly.propagate` (zero start
   covariance). Eq. 9 is linear in the input densities, so each source is propagated once
   per run at unit scale and the joint covariance of the ``3K`` stacked errors is a linear
   combination ``sum_j v_j U_j`` of fixed matrices. Verified by Monte Carlo in
   :func:`monte_carlo_cross_check`.
2. GT noise. The GT is given relative to its first sample, so white GT noise ``n_k ~ N(0,
   N)`` at every point and ``n_0`` at the origin enter as ``n_k - Phi(t_k, 0) n_0``:
   ``Cov = delta_kl N + Phi(t_k, 0) N Phi(t_l, 0)^T`` with ``N = diag(s_xy^2, s_xy^2,
   s_th^2)``; the second term correlates all points of a run.
3. The origin is NOT a standstill in this data set (every run starts in motion: the runs
   were cut from continuous recordings). If GT's first sample is taken at encoder time
   ``tau_0``, GT is relative to the true pose ``P_0 ~ m_0 tau_0`` (``m_0`` the start
   velocity, world = start frame), and ``Rel(p, P_0) = (R(-c)(p_xy - (a, b)), theta - c)
   ~ p - Phi(t, 0) P_0``: ``e_k`` gains ``-Phi(t_k, 0) m_0 tau_0``. ``tau_0`` is a per-run
   random start-clock offset ``N(mu_tau, s_tau^2)``: mean a fixed effect, variance a
   rank-one term ``s_tau^2 g_k g_l^T``, ``g_k = Phi(t_k, 0) m_0``. ``m_0`` is GT's velocity
   over its first two samples (0.1 s).
4. Marker lever arm ``l`` (robot frame): the tracked marker's pose relative to its start
   is the axle's plus ``(R(theta_k) - I) l``: fixed-effect columns ``R(theta_k) - I``.
5. Systematic parameters. With the calibrated geometry, the remaining parameter error
   ``delta`` moves every point by ``J(t_k) delta`` (``J`` from
   :func:`odokit.systematic.sensitivities`, converted to relative parameters). The
   calibration estimate's covariance ``Sigma_cal`` enters as ``J_i Sigma_cal J_j^T`` for
   ALL pairs of points of all runs (fixed, always included). A per-set random offset
   ``delta_set ~ N(0, diag(s_d^2, s_d^2, s_b^2))`` adds ``J_i S J_j^T`` for points of the
   same set.
6. Likelihood. Stacked errors ``y ~ N(X beta, V)``, ``V = V_fix + sum_j v_j U_j``; the
   fixed effects are profiled out by generalised least squares and the variances fitted
   by maximum likelihood: ``-2 l = log|V| + r^T V^-1 r + n log(2 pi)``, ``r = y - X
   beta_hat``. Gradient (envelope theorem, ``beta_hat`` stationary):
   ``d(-2 l)/d v_j = tr(V^-1 U_j) - r^T V^-1 U_j V^-1 r``; minimised by L-BFGS-B over
   ``v_j >= 0`` (variances may sit on the boundary). 95 % profile-likelihood intervals:
   deviance rise of ``chi2_1(0.95)``.

7. GT noise is identified by the GT scatter inside the standstill intervals (see
   :func:`standstill_scatter`); with one standstill per run the standstill errors alone
   confound it with every per-run constant error.

Prediction of a held-out run: mean ``X beta_hat``, covariance ``V_fix + sum_j v_j U_j +
X Cov(beta_hat) X^T`` with the per-set term taken marginally (a new set draws a new offset).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, minimize

from odokit.core.kelly import EncoderNoise, ErrorSource, Trajectory, propagate
from odokit.core.error_model import WheelNoise as WheelRandomWalk
from odokit.core.error_model import Densities
from odokit.core.error_model import DensitySource as _Source
from odokit.io.optiodom import OptiOdomRun
from odokit.core.kinematics import integrate
from odokit.core.robot import DiffDrive
from odokit.core.systematic import sensitivities

F = NDArray[np.floating[Any]]
CHI2_1_95 = 3.841458820694124
CHI2_3_95 = 7.814727903251178


# ------------------------------------------------------------------ sources
@dataclass(frozen=True)
class TurnSlip(_Source):
    """Heading noise per radian turned: input density ``q_tt = sigma^2 |dtheta|`` per sample
    (tyre scrub while turning; on a spot turn it has eq. 4's shape, on arcs it does not)."""

    sigma: float = 1.0

    def densities(self, traj: Trajectory) -> Densities:
        z = np.zeros_like(traj.ds)
        return z, z, self.sigma**2 * np.abs(traj.dtheta)

    def scaled(self, f: float) -> TurnSlip:
        return TurnSlip(self.sigma * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"sigma": self.sigma}


@dataclass(frozen=True)
class TurnDisplacement(_Source):
    """Distance noise per radian turned: ``q_ss = sigma^2 |dtheta|`` (a spot turn's scrub
    displaces the axle centre; along the heading, which sweeps during the turn). Zero on
    straight lines. Post-hoc candidate (not in the pre-registered list)."""

    sigma: float = 1.0

    def densities(self, traj: Trajectory) -> Densities:
        z = np.zeros_like(traj.ds)
        return self.sigma**2 * np.abs(traj.dtheta), z, z

    def scaled(self, f: float) -> TurnDisplacement:
        return TurnDisplacement(self.sigma * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"sigma": self.sigma}


def unit_sources() -> dict[str, ErrorSource]:
    """Kelly sources at unit scale, keyed by the name of their standard deviation."""
    return {
        "k_left": WheelRandomWalk(1.0, 0.0),
        "k_right": WheelRandomWalk(0.0, 1.0),
        "turn": TurnSlip(1.0),
        "along": EncoderNoise(1.0),  # distance noise per metre, variance sigma^2 |ds|
        "turn_disp": TurnDisplacement(1.0),
    }


def wrap(a: F | float) -> F:
    """Angle(s) wrapped to (-pi, pi]."""
    out: F = -((-np.asarray(a, dtype=float) + math.pi) % (2 * math.pi) - math.pi)
    return out


def phi(pt: F, ps: F) -> F:
    """Kelly's ``Phi(t, s)`` from the two poses (positions only matter)."""
    return np.array([[1.0, 0.0, -(pt[1] - ps[1])], [0.0, 1.0, pt[0] - ps[0]], [0.0, 0.0, 1.0]])


def joint_from_history(p: F, poses: F) -> F:
    """Joint covariance of errors at K points from their marginal covariances.

    Parameters
    ----------
    p : (K, 3, 3) covariance history at the points (time order)
    poses : (K, 3) odometry poses at the points

    Returns
    -------
    (3K, 3K) matrix with blocks ``P(s) Phi(t, s)^T`` for ``s <= t`` (derivation 1).
    """
    k = p.shape[0]
    out = np.zeros((3 * k, 3 * k))
    for a in range(k):
        out[3 * a : 3 * a + 3, 3 * a : 3 * a + 3] = p[a]
        for b in range(a + 1, k):
            c = p[a] @ phi(poses[b], poses[a]).T
            out[3 * a : 3 * a + 3, 3 * b : 3 * b + 3] = c
            out[3 * b : 3 * b + 3, 3 * a : 3 * a + 3] = c.T
    return 0.5 * (out + out.T)


# ------------------------------------------------------------------ standstill points
def standstill_points(
    run: OptiOdomRun, *, min_len: int = 5, v_max: float = 0.01, w_max: float = 0.05
) -> NDArray[np.int64]:
    """Pose indices of the midpoints of the run's standstill intervals (origin excluded).

    A standstill interval: both wheels' tick increments zero for ``>= min_len``
    consecutive samples, and the GT's net displacement over the interval below ``v_max``
    (m/s) and ``w_max`` (rad/s) times its duration (the net displacement, because the
    sample-to-sample GT speed is dominated by its ~1 mm noise). Tick sample ``i`` is the
    cycle ending at pose ``i + 1``, so zero ticks ``a..b-1`` leave poses ``a..b`` equal.
    """
    z = (run.ticks_left == 0) & (run.ticks_right == 0)
    d = np.diff(np.r_[0, z.astype(int), 0])
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    out = []
    for a, b in zip(starts, ends, strict=True):
        if b - a < min_len:
            continue
        dur = run.t[b] - run.t[a]
        g = run.gt[b] - run.gt[a]
        if math.hypot(g[0], g[1]) < v_max * dur and abs(g[2]) < w_max * dur:
            m = (a + b) // 2
            if m > 0:
                out.append(m)
    return np.array(out, dtype=np.int64)


def standstill_scatter(run: OptiOdomRun, idx: NDArray[np.int64]) -> tuple[F, int]:
    """GT scatter while at rest: per coordinate, the sum of squared deviations of the GT
    samples strictly inside each standstill interval from their interval mean, and its
    degrees of freedom (samples - 1, summed over intervals).

    Derivation 7: white GT noise of variance ``s_c^2`` makes each coordinate's sum of
    squares ``s_c^2 chi2(n_i - 1)``, independent of the interval mean (hence of the error
    at the midpoint up to the midpoint sample's share, neglected). It adds
    ``sum_c [dof log s_c^2 + SS_c / s_c^2]`` to the deviance and identifies the GT noise,
    which the standstill errors alone confound with every per-run constant error.
    """
    z = (run.ticks_left == 0) & (run.ticks_right == 0)
    d = np.diff(np.r_[0, z.astype(int), 0])
    ss, dof = np.zeros(3), 0
    for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True):
        if (a + b) // 2 not in set(idx.tolist()):
            continue
        g = run.gt[a + 1 : b]  # poses a..b are equal; keep the inner ones
        if g.shape[0] >= 2:
            ss += ((g - g.mean(axis=0)) ** 2).sum(axis=0)
            dof += g.shape[0] - 1
    return ss, dof


def start_velocity(run: OptiOdomRun) -> F:
    """GT's velocity over its first two samples (world = GT start frame), (3,)."""
    out: F = np.asarray((run.gt[2] - run.gt[0]) / (run.t[2] - run.t[0]), dtype=float)
    return out


# ------------------------------------------------------------------ per-run blocks
@dataclass
class RunBlock:
    """Everything the likelihood needs from one run, at unit scale.

    Attributes
    ----------
    name, set_id, kind : identifiers (kind: square, circular, line, turn)
    idx : (K,) pose indices of the standstill points
    y : (3K,) errors GT - odometry (heading wrapped)
    units : name -> (3K, 3K) unit covariance of a within-run variance term
    jsys : (3K, 3) sensitivity to the relative parameters
    x : (3K, 3) fixed-effect columns: start-clock mean (s), lever arm x, y (m)
    """

    name: str
    set_id: str
    kind: str
    idx: NDArray[np.int64]
    y: F
    units: dict[str, F]
    jsys: F
    x: F
    odo: F = field(default_factory=lambda: np.zeros((0, 3)))
    ss: F = field(default_factory=lambda: np.zeros(3))  # GT scatter at rest: sums of squares
    ss_dof: int = 0  # their degrees of freedom (per coordinate)


def run_kind(kind: str, run: OptiOdomRun) -> str:
    """square / circular / line / turn (ivanjko runs split by their total turn)."""
    if kind != "ivanjko":
        return kind
    return "turn" if abs(run.gt[-1, 2]) > 1.0 else "line"


def build_run(run: OptiOdomRun, robot: DiffDrive, set_id: str, kind: str) -> RunBlock:
    """Standstill errors and unit matrices of one run (derivations 1-5)."""
    dl, dr = run.wheel_distances(robot)
    traj = Trajectory.from_wheels(dl, dr, robot.wheel_base, dt=np.diff(run.t))
    odo = traj.poses
    idx = standstill_points(run)
    if idx.size == 0:  # fall back to the last pose (the robot is at rest there)
        idx = np.array([odo.shape[0] - 1])
    k = idx.size
    e = run.gt[idx] - odo[idx]
    e[:, 2] = wrap(e[:, 2])
    units: dict[str, F] = {}
    for name, src in unit_sources().items():
        covs = propagate(traj, src).covs
        units[name] = joint_from_history(np.asarray(covs[idx]), odo[idx])
    # GT noise (derivation 2)
    ph0 = np.concatenate([phi(odo[i], odo[0]) for i in idx])  # (3K, 3)
    for name, dg in (("gt_pos", np.diag([1.0, 1.0, 0.0])), ("gt_head", np.diag([0.0, 0.0, 1.0]))):
        units[name] = np.kron(np.eye(k), dg) + ph0 @ dg @ ph0.T
    # start clock (derivation 3)
    g = ph0 @ start_velocity(run)
    units["tau"] = np.outer(g, g)
    x = np.zeros((3 * k, 3))
    x[:, 0] = -g
    th = run.gt[idx, 2]
    for a in range(k):
        c, s = math.cos(th[a]), math.sin(th[a])
        x[3 * a : 3 * a + 2, 1:] = [[c - 1, -s], [s, c - 1]]
    sens = sensitivities(traj, ("left_scale", "right_scale", "wheel_base"))
    jsys = np.stack(
        [sens["left_scale"][idx], sens["right_scale"][idx], sens["wheel_base"][idx] * robot.wheel_base],
        axis=-1,
    ).reshape(3 * k, 3)
    ss, dof = standstill_scatter(run, idx)
    blk = RunBlock(run.name, set_id, run_kind(kind, run), idx, e.ravel(), units, jsys, x, odo[idx], ss, dof)
    add_constant_diag(blk, run, robot)
    return blk


# ------------------------------------------------------------------ data set and likelihood
WITHIN = ("k_left", "k_right", "turn", "along", "turn_disp", "gt_pos", "gt_head", "tau")
ACROSS = ("re_d", "re_b")  # per-set random parameter offsets
SCALE = {
    "k_left": 1e-3, "k_right": 1e-3, "k_sym": 1e-3, "turn": 3e-3, "along": 1e-3,
    "gt_pos": 1e-3, "gt_head": 3e-3, "tau": 0.02, "re_d": 1e-3, "re_b": 1e-3,
    "cd_pos": 1e-3, "cd_head": 3e-3, "turn_disp": 1e-3,
}
UNIT_LABEL = {
    "k_left": "m^1/2", "k_right": "m^1/2", "k_sym": "m^1/2", "turn": "rad^1/2", "along": "m^1/2",
    "gt_pos": "m", "gt_head": "rad", "tau": "s", "re_d": "(rel.)", "re_b": "(rel.)",
    "cd_pos": "m/m^1/2", "cd_head": "rad/rad^1/2", "turn_disp": "m/rad^1/2",
}
FIXED_NAMES = ("mu_tau", "lever_x", "lever_y")


@dataclass
class DataSet:
    """Stacked standstill errors of several runs.

    ``units`` are (n, n) unit covariances of every variance parameter (``k_sym`` is
    ``k_left`` + ``k_right``); ``v_fix`` the fixed calibrated-parameter term; ``x`` the
    (n, 3) fixed-effect columns; ``slices`` each run's rows.
    """

    blocks: list[RunBlock]
    y: F
    x: F
    units: dict[str, F]
    v_fix: F
    slices: list[slice]
    jsys: F
    ss_xy: float = 0.0
    dof_xy: int = 0
    ss_th: float = 0.0
    dof_th: int = 0

    @property
    def n(self) -> int:
        return int(self.y.size)


def assemble(blocks: Sequence[RunBlock], sigma_cal: F) -> DataSet:
    """Stack runs; per-set terms couple runs of the same set, ``sigma_cal`` all runs."""
    n = sum(b.y.size for b in blocks)
    y = np.concatenate([b.y for b in blocks])
    x = np.concatenate([b.x for b in blocks])
    j = np.concatenate([b.jsys for b in blocks])
    units: dict[str, F] = {k: np.zeros((n, n)) for k in (*WITHIN, *ACROSS, "cd_pos", "cd_head")}
    slices = []
    o = 0
    for b in blocks:
        s = slice(o, o + b.y.size)
        slices.append(s)
        for k in WITHIN:
            units[k][s, s] = b.units[k]
        o += b.y.size
    units["k_sym"] = units["k_left"] + units["k_right"]
    sets = np.array([b.set_id for b in blocks])
    for a, ba in enumerate(blocks):
        for c, bc in enumerate(blocks):
            if sets[a] == sets[c]:
                units["re_d"][slices[a], slices[c]] = ba.jsys @ np.diag([1.0, 1.0, 0.0]) @ bc.jsys.T
                units["re_b"][slices[a], slices[c]] = ba.jsys @ np.diag([0.0, 0.0, 1.0]) @ bc.jsys.T
    for b, s in zip(blocks, slices, strict=True):
        cp, ch = constant_diag_units(b)
        units["cd_pos"][s, s] = cp
        units["cd_head"][s, s] = ch
    v_fix = j @ sigma_cal @ j.T
    ss = np.sum([b.ss for b in blocks], axis=0)
    dof = int(sum(b.ss_dof for b in blocks))
    return DataSet(list(blocks), y, x, units, 0.5 * (v_fix + v_fix.T), slices, j,
                   float(ss[0] + ss[1]), 2 * dof, float(ss[2]), dof)


def constant_diag_units(b: RunBlock) -> tuple[F, F]:
    """Constant diagonal growth model: variance ``q_p`` per metre (x, y), ``q_h`` per radian
    turned (heading), independent increments, so ``Cov(e_k, e_l) = D(min(k, l))``."""
    return b.units["cd_pos_src"], b.units["cd_head_src"]


def add_constant_diag(b: RunBlock, run: OptiOdomRun, robot: DiffDrive) -> None:
    """Attach the constant-diagonal unit matrices to a block (path length, angle turned)."""
    dl, dr = run.wheel_distances(robot)
    s = np.r_[0.0, np.cumsum(np.abs(0.5 * (dl + dr)))][b.idx]
    a = np.r_[0.0, np.cumsum(np.abs((dr - dl) / robot.wheel_base))][b.idx]
    k = b.idx.size
    mp, mh = np.minimum.outer(s, s), np.minimum.outer(a, a)
    b.units["cd_pos_src"] = np.kron(mp, np.diag([1.0, 1.0, 0.0]))
    b.units["cd_head_src"] = np.kron(mh, np.diag([0.0, 0.0, 1.0]))
    assert b.units["cd_pos_src"].shape == (3 * k, 3 * k)


@dataclass(frozen=True)
class Model:
    """Free variance parameters (standard deviations) and fixed-effect columns used."""

    free: tuple[str, ...]
    fixed_effects: tuple[int, ...] = ()  # indices into FIXED_NAMES
    held: tuple[tuple[str, float], ...] = ()  # variance parameters held at a value
    offset: tuple[tuple[int, float], ...] = ()  # fixed effects held at a value
    use_v_fix: bool = True
    use_scatter: bool = True  # derivation 7: GT scatter at rest informs the GT noise

    @property
    def n_params(self) -> int:
        return len(self.free) + len(self.fixed_effects)


@dataclass(frozen=True)
class Fit:
    model: Model
    sd: dict[str, float]
    beta: F
    beta_cov: F
    deviance: float
    n_obs: int

    @property
    def aic(self) -> float:
        return self.deviance + 2 * self.model.n_params

    @property
    def bic(self) -> float:
        return self.deviance + self.model.n_params * math.log(self.n_obs)


def _cov(ds: DataSet, m: Model, var: dict[str, float]) -> F:
    v = ds.v_fix.copy() if m.use_v_fix else np.zeros((ds.n, ds.n))
    for k, vk in var.items():
        if vk:
            v += vk * ds.units[k]
    return v + 1e-14 * np.eye(ds.n)


def _ml(ds: DataSet, m: Model, var: dict[str, float], grad: bool = False) -> tuple[float, F, F, F | None]:
    """-2 log L with the fixed effects profiled out; optionally the gradient w.r.t. the
    free variances (derivation 6)."""
    v = _cov(ds, m, var)
    try:
        lc = np.linalg.cholesky(v)
    except np.linalg.LinAlgError:
        return math.inf, np.zeros(len(m.fixed_effects)), np.eye(len(m.fixed_effects)), None
    vinv = np.linalg.inv(v)
    y = ds.y.copy()
    for j, val in m.offset:
        y = y - val * ds.x[:, j]
    x = ds.x[:, list(m.fixed_effects)]
    if x.shape[1]:
        a = x.T @ vinv @ x
        beta = np.linalg.solve(a, x.T @ vinv @ y)
        bcov = np.linalg.inv(a)
        r = y - x @ beta
    else:
        beta, bcov, r = np.zeros(0), np.zeros((0, 0)), y
    w = vinv @ r
    dev = float(2 * np.log(np.diag(lc)).sum() + r @ w + ds.n * math.log(2 * math.pi))
    extra: dict[str, float] = {}
    if m.use_scatter:
        for k, ssk, dofk in (("gt_pos", ds.ss_xy, ds.dof_xy), ("gt_head", ds.ss_th, ds.dof_th)):
            if dofk:
                vk = var.get(k, 0.0)
                if vk <= 0:
                    return math.inf, beta, bcov, None
                dev += dofk * math.log(vk) + ssk / vk + dofk * math.log(2 * math.pi)
                extra[k] = dofk / vk - ssk / vk**2
    g = None
    if grad:
        g = np.array([float(np.sum(vinv * ds.units[k]) - w @ ds.units[k] @ w) + extra.get(k, 0.0) for k in m.free])
    return dev, beta, bcov, g


def fit(ds: DataSet, m: Model, start: dict[str, float] | None = None, quick: bool = False) -> Fit:
    """ML estimates of the free standard deviations (L-BFGS-B on scaled variances >= 0,
    started from ``start`` and from the scales; the better optimum is kept)."""
    held = dict(m.held)
    sc = np.array([SCALE[k] ** 2 for k in m.free])

    def f(z: F) -> tuple[float, F]:
        var = dict(held)
        var.update({k: float(zi) * s for k, zi, s in zip(m.free, z, sc, strict=True)})
        dev, _, _, g = _ml(ds, m, var, grad=True)
        if not math.isfinite(dev) or g is None:
            return 1e30, np.zeros_like(z)
        return dev, g * sc

    best = None
    starts = [] if (quick and start) else [np.ones(len(m.free)) * 0.5]
    if start:
        starts.append(np.array([max((start.get(k, 0.0) ** 2) / s, 1e-3) for k, s in zip(m.free, sc, strict=True)]))
    for z0 in starts:
        if not m.free:
            break
        lb = [1e-6 if (m.use_scatter and k in ("gt_pos", "gt_head")) else 0.0 for k in m.free]
        z0 = np.maximum(z0, np.array(lb) * 10)
        res = minimize(f, z0, jac=True, method="L-BFGS-B", bounds=[(b, None) for b in lb],
                       options={"maxiter": 500, "ftol": 1e-13, "gtol": 1e-9})
        if best is None or res.fun < best.fun:
            best = res
    var = dict(held)
    if best is not None:
        var.update({k: float(zi) * s for k, zi, s in zip(m.free, best.x, sc, strict=True)})
    dev, beta, bcov, _ = _ml(ds, m, var)
    sd = {k: math.sqrt(max(v, 0.0)) for k, v in var.items()}
    return Fit(m, sd, beta, bcov, dev, ds.n)


def profile_interval(ds: DataSet, best: Fit, name: str) -> tuple[float, float]:
    """95 % profile-likelihood interval of a standard deviation or a fixed effect."""
    target = best.deviance + CHI2_1_95
    m = best.model
    if name in FIXED_NAMES:
        j = FIXED_NAMES.index(name)
        pos = m.fixed_effects.index(j)
        hat = float(best.beta[pos])
        se = math.sqrt(best.beta_cov[pos, pos])
        other_fx = tuple(i for i in m.fixed_effects if i != j)

        def prof(val: float) -> float:
            mm = Model(m.free, other_fx, m.held, (*m.offset, (j, val)), m.use_v_fix, m.use_scatter)
            return fit(ds, mm, best.sd, quick=True).deviance - target

        lo_b, hi_b = hat - 2 * se, hat + 2 * se
        for _ in range(20):
            if prof(lo_b) > 0:
                break
            lo_b = hat - 2 * (hat - lo_b)
        for _ in range(20):
            if prof(hi_b) > 0:
                break
            hi_b = hat + 2 * (hi_b - hat)
        return brentq(prof, lo_b, hat, xtol=5e-3 * se), brentq(prof, hat, hi_b, xtol=5e-3 * se)
    others = tuple(k for k in m.free if k != name)

    def prof_sd(s: float) -> float:
        mm = Model(others, m.fixed_effects, (*m.held, (name, s * s)), m.offset, m.use_v_fix, m.use_scatter)
        return fit(ds, mm, best.sd, quick=True).deviance - target

    hat = best.sd[name]
    scale = max(hat, 0.05 * SCALE[name])
    lo = 0.0
    floor = 1e-3 * scale if (m.use_scatter and name in ("gt_pos", "gt_head")) else 0.0
    if prof_sd(floor) > 0:
        lo = brentq(prof_sd, floor, hat, xtol=5e-3 * scale)
    hi_b = hat + scale
    for _ in range(40):
        if prof_sd(hi_b) > 0:
            break
        hi_b = hat + 2 * (hi_b - hat)
    return lo, brentq(prof_sd, hat, hi_b, xtol=5e-3 * scale)


def _held_var(f: Fit) -> dict[str, float]:
    return {k: v * v for k, v in f.sd.items()}


def predict(ds: DataSet, f: Fit) -> tuple[F, F]:
    """Predicted mean and covariance of the stacked errors of (held-out) runs ``ds``.

    The per-set offset enters marginally; the fixed-effect estimate's covariance and the
    fixed calibrated-parameter term are included (see the module docstring).
    """
    m = f.model
    var = _held_var(f)
    v = _cov(ds, m, var)
    x = ds.x[:, list(m.fixed_effects)]
    mean = x @ f.beta if x.shape[1] else np.zeros(ds.n)
    for j, val in m.offset:
        mean = mean + val * ds.x[:, j]
    if x.shape[1]:
        v = v + x @ f.beta_cov @ x.T
    return mean, v


def gt_part(ds: DataSet, f: Fit) -> F:
    """The fitted GT-noise part of the covariance (to swap it for a fixed GT noise)."""
    return f.sd.get("gt_pos", 0.0) ** 2 * ds.units["gt_pos"] + f.sd.get("gt_head", 0.0) ** 2 * ds.units["gt_head"]


# ------------------------------------------------------------------ Monte Carlo check
def _integrate_many(dl: F, dr: F, b: float) -> F:
    """Exact-arc dead reckoning of many wheel logs at once, (R, N) -> (R, N + 1, 3)."""
    ds, dth = 0.5 * (dl + dr), (dr - dl) / b
    th = np.concatenate([np.zeros((dl.shape[0], 1)), np.cumsum(dth, axis=1)], axis=1)
    chord = ds * np.sinc(dth / (2 * math.pi))
    mid = th[:, :-1] + 0.5 * dth
    x = np.concatenate([np.zeros((dl.shape[0], 1)), np.cumsum(chord * np.cos(mid), axis=1)], axis=1)
    y = np.concatenate([np.zeros((dl.shape[0], 1)), np.cumsum(chord * np.sin(mid), axis=1)], axis=1)
    return np.stack([x, y, th], axis=-1)


def test_path(b: float = 0.2) -> tuple[F, F, NDArray[np.int64]]:
    """A short path with four standstills: 1 m line, stop, spot turn +pi/2, stop, 1 m arc
    of radius 0.5 m, stop, spot turn -pi, stop (20 Hz, 0.1 m/s, 1 rad/s)."""
    seg: list[tuple[F, F]] = []
    stops = []

    def add(dl: F, dr: F) -> None:
        seg.append((dl, dr))

    def stop() -> None:
        add(np.zeros(10), np.zeros(10))
        stops.append(sum(s[0].size for s in seg) - 5)

    add(np.full(200, 0.005), np.full(200, 0.005)); stop()
    n = int(round(math.pi / 2 / 0.05)); w = math.pi / 2 / n * b / 2
    add(np.full(n, -w), np.full(n, w)); stop()
    r, ds = 0.5, 0.005; dth = ds / r
    add(np.full(200, ds - dth * b / 2), np.full(200, ds + dth * b / 2)); stop()
    n = int(round(math.pi / 0.05)); w = math.pi / n * b / 2
    add(np.full(n, w), np.full(n, -w)); stop()
    dl = np.concatenate([s[0] for s in seg]); dr = np.concatenate([s[1] for s in seg])
    return dl, dr, np.array(stops)


def monte_carlo_cross_check(
    k_left: float = 2e-3, k_right: float = 1.5e-3, turn: float = 5e-3, reps: int = 20000, seed: int = 0
) -> dict[str, float]:
    """Monte Carlo of per-sample wheel noise (eq. 4) and turn slip on :func:`test_path`:
    empirical ``Cov(e(s), e(t))`` at the standstill points against the linearized
    ``P(s) Phi(t, s)^T`` (and against the naive ``P(s)``, which ignores ``Phi``, to show
    the check can fail). Returns the largest |z| of the element differences (MC standard
    errors from the normal-theory variance of a sample covariance) for both."""
    b = 0.2
    dl, dr, idx = test_path(b)
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((2, reps, dl.size))
    tl = dl + k_left * np.sqrt(np.abs(dl)) * z[0]
    tr = dr + k_right * np.sqrt(np.abs(dr)) * z[1]
    # turn slip: heading input noise sigma^2 |dtheta| -> opposite wheel increments
    extra = turn * np.sqrt(np.abs((dr - dl) / b)) * rng.standard_normal((reps, dl.size))
    tl, tr = tl - 0.5 * b * extra, tr + 0.5 * b * extra
    true = _integrate_many(tl, tr, b)[:, idx]
    nom = integrate(dl, dr, b)
    e = (true - nom[idx]).reshape(reps, -1)
    emp = np.cov(e, rowvar=False)
    traj = Trajectory.from_wheels(dl, dr, b)
    covs = propagate(traj, WheelRandomWalk(k_left, k_right) + TurnSlip(turn)).covs
    model = joint_from_history(np.asarray(covs[idx]), nom[idx])
    naive = np.zeros_like(model)
    for a in range(idx.size):
        for c in range(idx.size):
            naive[3 * a : 3 * a + 3, 3 * c : 3 * c + 3] = covs[idx[min(a, c)]]
    d = np.sqrt(np.diag(emp))
    se = np.sqrt((emp**2 + np.outer(d**2, d**2)) / (reps - 1))
    corr_err = np.abs(emp - model) / np.outer(d, d)
    return {
        "max_abs_z_model": float(np.max(np.abs(emp - model) / se)),
        "max_abs_z_naive": float(np.max(np.abs(emp - naive) / se)),
        "max_corr_diff_model": float(np.max(corr_err)),
        "max_rel_diag_diff": float(np.max(np.abs(np.diag(emp) - np.diag(model)) / np.diag(model))),
        "points": float(idx.size),
        "reps": float(reps),
    }

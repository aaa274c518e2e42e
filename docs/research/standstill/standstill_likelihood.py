"""The data set, the likelihood, its fit, profile intervals and prediction.

Part of the prototype indexed by :mod:`standstill` (its docstring has the derivations).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize
from standstill_blocks import RunBlock, constant_diag_units
from standstill_sources import CHI2_1_95, F

WITHIN = ("k_left", "k_right", "turn", "along", "turn_disp", "gt_pos", "gt_head", "tau")
ACROSS = ("re_d", "re_b")  # per-set random parameter offsets
SCALE = {
    "k_left": 1e-3,
    "k_right": 1e-3,
    "k_sym": 1e-3,
    "turn": 3e-3,
    "along": 1e-3,
    "gt_pos": 1e-3,
    "gt_head": 3e-3,
    "tau": 0.02,
    "re_d": 1e-3,
    "re_b": 1e-3,
    "cd_pos": 1e-3,
    "cd_head": 3e-3,
    "turn_disp": 1e-3,
}
UNIT_LABEL = {
    "k_left": "m^1/2",
    "k_right": "m^1/2",
    "k_sym": "m^1/2",
    "turn": "rad^1/2",
    "along": "m^1/2",
    "gt_pos": "m",
    "gt_head": "rad",
    "tau": "s",
    "re_d": "(rel.)",
    "re_b": "(rel.)",
    "cd_pos": "m/m^1/2",
    "cd_head": "rad/rad^1/2",
    "turn_disp": "m/rad^1/2",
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
    return DataSet(
        list(blocks),
        y,
        x,
        units,
        0.5 * (v_fix + v_fix.T),
        slices,
        j,
        float(ss[0] + ss[1]),
        2 * dof,
        float(ss[2]),
        dof,
    )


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


def _ml(
    ds: DataSet, m: Model, var: dict[str, float], grad: bool = False
) -> tuple[float, F, F, F | None]:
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
        g = np.array(
            [
                float(np.sum(vinv * ds.units[k]) - w @ ds.units[k] @ w) + extra.get(k, 0.0)
                for k in m.free
            ]
        )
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
        starts.append(
            np.array(
                [max((start.get(k, 0.0) ** 2) / s, 1e-3) for k, s in zip(m.free, sc, strict=True)]
            )
        )
    for z0 in starts:
        if not m.free:
            break
        lb = [1e-6 if (m.use_scatter and k in ("gt_pos", "gt_head")) else 0.0 for k in m.free]
        z0 = np.maximum(z0, np.array(lb) * 10)
        res = minimize(
            f,
            z0,
            jac=True,
            method="L-BFGS-B",
            bounds=[(b, None) for b in lb],
            options={"maxiter": 500, "ftol": 1e-13, "gtol": 1e-9},
        )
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
        mm = Model(
            others, m.fixed_effects, (*m.held, (name, s * s)), m.offset, m.use_v_fix, m.use_scatter
        )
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
    return (
        f.sd.get("gt_pos", 0.0) ** 2 * ds.units["gt_pos"]
        + f.sd.get("gt_head", 0.0) ** 2 * ds.units["gt_head"]
    )

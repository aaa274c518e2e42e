"""REML likelihood of the windows, its fit and profile intervals (section 3).

Part of the prototype indexed by :mod:`model` (its docstring has the derivations).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from honesty_clock import CHI2_1_95, F
from honesty_sources import TERMS, RandomParameters
from honesty_windows import Windows, build_windows, perturbed
from scipy.optimize import brentq, minimize

from odokit.io.optiodom import OptiOdomRun


@dataclass(frozen=True)
class REMLParts:
    deviance: float
    beta: F
    beta_cov: F


def _reml(win: Windows, cov: F, s_re: F) -> REMLParts:
    """-2 log restricted likelihood of the linear mixed model, vectorised over windows.

    Per run ``k``: ``r_k ~ N(X_k beta, V_k)``, ``V_k = D_k + Z_k S Z_k^T`` (``D_k`` block
    diagonal of the window covariances). Woodbury with a possibly singular ``S``:
    ``V^-1 = D^-1 - D^-1 Z H Z^T D^-1``, ``H = (I + S M)^-1 S``, ``M = Z^T D^-1 Z``, and
    ``log|V| = log|D| + log|I + S M|``. With ``A = sum_k X_k^T V_k^-1 X_k`` and
    ``c = sum_k X_k^T V_k^-1 r_k``: ``beta_hat = A^-1 c`` and
    ``-2 l_R = sum_k (log|V_k| + r_k^T V_k^-1 r_k) - c^T A^-1 c + log|A|`` (+ const).
    """
    try:
        lc = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return REMLParts(math.inf, np.zeros(win.x.shape[2]), np.eye(win.x.shape[2]))
    dinv = np.linalg.inv(cov)
    logdet = 2.0 * np.log(np.diagonal(lc, axis1=1, axis2=2)).sum()
    dr = np.einsum("nij,nj->ni", dinv, win.r)
    rdr = np.einsum("ni,ni->", win.r, dr)
    xdr = np.einsum("nik,ni->k", win.x, dr)
    dx = np.einsum("nij,njk->nik", dinv, win.x)
    xdx = np.einsum("nil,nik->lk", win.x, dx)
    if np.any(s_re):
        starts = np.flatnonzero(np.r_[True, np.diff(win.run) != 0])
        zdr = np.add.reduceat(np.einsum("nik,ni->nk", win.z, dr), starts, axis=0)
        zdz = np.add.reduceat(
            np.einsum("nil,nik->nlk", win.z, np.einsum("nij,njk->nik", dinv, win.z)), starts, axis=0
        )
        zdx = np.add.reduceat(np.einsum("nil,nik->nlk", win.z, dx), starts, axis=0)
        eye = np.eye(3)
        k = eye + s_re[None] @ zdz
        h = np.linalg.solve(k, np.broadcast_to(s_re, k.shape))
        logdet += float(np.sum(np.linalg.slogdet(k)[1]))
        rdr -= float(np.einsum("ki,kij,kj->", zdr, h, zdr))
        xdr = xdr - np.einsum("kil,kij,kj->l", zdx, h, zdr)
        xdx = xdx - np.einsum("kil,kij,kjm->lm", zdx, h, zdx)
    try:
        la = np.linalg.cholesky(xdx)
    except np.linalg.LinAlgError:
        return REMLParts(math.inf, np.zeros(win.x.shape[2]), np.eye(win.x.shape[2]))
    beta = np.linalg.solve(xdx, xdr)
    dev = float(logdet + rdr - xdr @ beta + 2.0 * np.log(np.diag(la)).sum())
    return REMLParts(dev, beta, np.linalg.inv(xdx))


@dataclass(frozen=True)
class Spec:
    """Which variance parameters are free; the others are held at ``fixed`` (default 0)."""

    free: tuple[str, ...]
    fixed: tuple[tuple[str, float], ...] = ()

    @staticmethod
    def from_terms(terms: str) -> Spec:
        return Spec(tuple(n for t in terms for n in TERMS[t]))


def _assemble(win: Windows, sd: dict[str, float]) -> tuple[F, F]:
    cov = np.zeros_like(win.r[:, :, None] * win.r[:, None, :])
    for name, u in win.units.items():
        s = sd.get(name, 0.0)
        if s:
            cov += s * s * u
    cov += 1e-16 * np.eye(3)
    s_re = RandomParameters(sd.get("re_diameter", 0.0), sd.get("re_base", 0.0)).matrix()
    return cov, s_re


def deviance(win: Windows, sd: dict[str, float]) -> REMLParts:
    """REML deviance at the standard deviations ``sd`` (names of :data:`TERMS`)."""
    cov, s_re = _assemble(win, sd)
    return _reml(win, cov, s_re)


# typical scales, used to condition the optimiser (sd = scale * z)
SCALE = {
    "k_sym": 1e-3,
    "cd_pos": 3e-4,
    "cd_head": 1e-3,
    "k_left": 1e-3,
    "k_right": 1e-3,
    "turn": 3e-3,
    "turn_disp": 1e-3,
    "along": 1e-3,
    "per_time": 1e-3,
    "re_diameter": 1e-3,
    "re_base": 1e-3,
    "gt_pos": 1e-3,
    "gt_head": 2e-3,
}


@dataclass(frozen=True)
class Fit:
    spec: Spec
    sd: dict[str, float]
    deviance: float
    beta: F
    beta_cov: F
    n_params: int
    n_obs: int

    @property
    def aic(self) -> float:
        return self.deviance + 2 * self.n_params

    @property
    def bic(self) -> float:
        return self.deviance + self.n_params * math.log(self.n_obs)


def _objective(win: Windows, spec: Spec) -> tuple[dict[str, float], callable]:  # type: ignore[valid-type]
    base = dict(spec.fixed)

    def f(z: F) -> float:
        sd = dict(base)
        for name, zi in zip(spec.free, z, strict=True):
            sd[name] = SCALE[name] * float(zi)
        return deviance(win, sd).deviance

    return base, f


def fit(win: Windows, spec: Spec, start: dict[str, float] | None = None) -> Fit:
    """REML estimates of the free standard deviations (signs are irrelevant: variances are
    their squares, which lets the optimiser reach a variance of exactly zero)."""
    base, f = _objective(win, spec)
    z0 = np.array([(start or {}).get(n, SCALE[n]) / SCALE[n] for n in spec.free], dtype=float)
    z0 = np.where(np.abs(z0) < 1e-3, 0.3, z0)
    best = None
    for z in (z0, np.ones_like(z0)):
        res = minimize(
            f,
            z,
            method="Nelder-Mead",
            options={"xatol": 1e-5, "fatol": 1e-7, "maxiter": 8000, "maxfev": 8000},
        )
        res = minimize(
            f,
            res.x,
            method="Nelder-Mead",
            options={"xatol": 1e-6, "fatol": 1e-8, "maxiter": 8000, "maxfev": 8000},
        )
        if best is None or res.fun < best.fun:
            best = res
    assert best is not None
    sd = dict(base)
    for name, zi in zip(spec.free, best.x, strict=True):
        sd[name] = abs(SCALE[name] * float(zi))
    parts = deviance(win, sd)
    return Fit(
        spec,
        sd,
        parts.deviance,
        parts.beta,
        parts.beta_cov,
        len(spec.free),
        win.r.size - win.x.shape[2],
    )


def profile_intervals(
    win: Windows, best: Fit, names: Sequence[str] | None = None
) -> dict[str, tuple[float, float]]:
    """95 % profile-likelihood intervals of the standard deviations.

    For parameter ``j`` the profile deviance ``d_j(s) = min over the others of dev`` is
    compared with ``dev_min + chi2_1(0.95)``; the interval is where it lies below. The
    lower end is 0 when the profile at ``s = 0`` is below the threshold (a boundary; the
    interval is then conservative, the boundary LR being a 50:50 chi2_0/chi2_1 mixture).
    """
    names = list(best.spec.free if names is None else names)
    out: dict[str, tuple[float, float]] = {}
    target = best.deviance + CHI2_1_95
    for name in names:
        others = tuple(n for n in best.spec.free if n != name)

        def prof(s: float, others: tuple[str, ...] = others, name: str = name) -> float:
            sp = Spec(others, (*best.spec.fixed, (name, s)))
            base, f = _objective(win, sp)
            z0 = np.array([best.sd[n] / SCALE[n] for n in others])
            z0 = np.where(np.abs(z0) < 1e-3, 0.1, z0)
            res = minimize(
                f, z0, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-5, "maxfev": 3000}
            )
            return float(res.fun) - target

        s_hat = best.sd[name]
        scale = max(s_hat, 0.05 * SCALE[name])
        lo = 0.0
        if prof(0.0) > 0:
            lo = brentq(prof, 0.0, s_hat, xtol=1e-3 * scale) if s_hat > 0 else 0.0
        hi_b = s_hat + scale
        for _ in range(30):
            if prof(hi_b) > 0:
                break
            hi_b = s_hat + 2 * (hi_b - s_hat)
        hi = brentq(prof, s_hat, hi_b, xtol=1e-3 * scale)
        out[name] = (lo, hi)
    return out


def relinearize(
    runs: Sequence[OptiOdomRun],
    win: Windows,
    beta: F,
    window: int,
    names: Sequence[str] = ("k_sym", "k_left", "k_right", "turn", "turn_disp", "along", "per_time"),
) -> Windows:
    """Windows rebuilt at the updated parameters and clock offsets (lever arm stays a fixed
    effect, its residual is linear)."""
    robot = perturbed(win.robot, beta[:3])
    clocks = win.taus.copy()
    # r(tau + d) = r0 + X d: the residual vanishes at d = -beta (the parameter and lever
    # columns are written with the opposite sign convention, +beta)
    clocks[:, 0] -= beta[5::2]
    clocks[:, 1] -= 1e-3 * beta[6::2]
    return build_windows(runs, robot, clocks, window, names)

"""Profile-likelihood intervals and likelihood-ratio tests: derivations 8 and 9 of
:mod:`odokit.calibration.error_fit`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy.stats import chi2

from odokit.calibration.error_fit._likelihood import Data, Fit
from odokit.calibration.error_fit._optimize import fit, information

__all__ = ["LR_ZERO", "lr_p_value", "profile_interval", "wald_se"]

LR_ZERO = 1e-6


def lr_p_value(lr: float, n_variances: int, n_fixed: int) -> float:
    """p-value of a likelihood-ratio statistic (derivation 9); an LR below
    ``LR_ZERO`` (the fits' own tolerance) counts as 0, the variance on its boundary."""
    lr = lr if lr > LR_ZERO else 0.0
    if n_variances:  # chi-bar-square over the boundary, one variance per test here
        w = [math.comb(n_variances, j) / 2**n_variances for j in range(n_variances + 1)]
        return float(
            sum(wj * (chi2.sf(lr, j) if j else float(lr <= 0.0)) for j, wj in enumerate(w))
        )
    return float(chi2.sf(lr, n_fixed))


def wald_se(data: Data, best: Fit) -> dict[str, float]:
    """Wald standard errors: of each free variance (8a) and of each fixed effect (GLS)."""
    m = best.model
    out = {f: math.sqrt(max(float(best.beta_cov[i, i]), 0.0)) for i, f in enumerate(m.fixed)}
    info = information(data, m, best.var) if m.free else None
    if info is not None:
        cov = 2.0 * np.linalg.pinv(info)  # information of l is half that of -2 l (10a)
        out.update({k: math.sqrt(max(float(cov[i, i]), 0.0)) for i, k in enumerate(m.free)})
    return out


def _profile_function(data: Data, best: Fit, name: str) -> Callable[[float, int], float]:
    """``theta, side -> D_p(theta)`` (derivation 8), warm-started per side."""
    m = best.model
    last = {-1: dict(best.var), 1: dict(best.var)}

    def prof(theta: float, side: int) -> float:
        if name in m.fixed:
            mm = replace(
                m, fixed=tuple(f for f in m.fixed if f != name), offset={**m.offset, name: theta}
            )
        else:
            mm = replace(
                m, free=tuple(k for k in m.free if k != name), held={**m.held, name: theta**2}
            )
        f = fit(data, mm, last[side], quick=True)
        if math.isfinite(f.deviance):
            last[side] = dict(f.var)
        return f.deviance - best.deviance

    return prof


def _end(
    prof: Callable[[float, int], float],
    hat: float,
    step: float,
    side: int,
    target: float,
    floor: float | None,
) -> float:
    """One end of the interval (8b, 8c): ``theta`` on ``side`` where ``D_p = target``.

    ``floor``: the lowest value allowed (a standard deviation's lower end, ``side = -1``);
    0 is returned when the floor is inside the interval.
    """
    c = math.sqrt(target)

    def r(theta: float) -> float:
        return math.sqrt(max(prof(theta, side), 0.0)) - c

    a, ra, b = hat, -c, hat + side * step
    for _ in range(60):  # (8b): extend along the line through (hat, -c) and (a, r(a))
        if floor is not None and b <= floor:  # side -1 only: is the floor inside?
            b, rb = floor, r(floor)
            if rb <= 0.0:
                return 0.0
        else:
            rb = r(b)
        if rb >= 0.0:
            break
        a, ra = b, rb
        grow = min(max(1.05 * c / max(ra + c, 1e-6 * c), 1.2), 4.0)
        b = hat + (a - hat) * grow
    else:
        return side * math.inf
    return _illinois(r, a, ra, b, rb, 1e-4 * step)


def _illinois(
    r: Callable[[float], float], a: float, ra: float, b: float, rb: float, xtol: float
) -> float:
    """Root of ``r`` between ``a`` and ``b`` (values ``ra < 0 <= rb``): regula falsi with
    the Illinois modification (8c); ``r`` is nearly linear, so a few steps suffice."""
    for _ in range(60):
        x = b - rb * (b - a) / (rb - ra)
        rx = r(x)
        if abs(rx) < 1e-3 or abs(b - a) < xtol:  # D_p within 0.004 of its target
            return x
        if (rx < 0.0) == (rb < 0.0):
            ra *= 0.5
        else:
            a, ra = b, rb
        b, rb = x, rx
    return b


def profile_interval(data: Data, best: Fit, name: str, alpha: float) -> tuple[float, float]:
    """``1 - alpha`` profile-likelihood interval of a standard deviation or a fixed effect."""
    target = float(chi2.ppf(1.0 - alpha, 1))
    prof = _profile_function(data, best, name)
    se = wald_se(data, best)
    z = math.sqrt(target)
    if name in best.model.fixed:
        hat = float(best.beta[best.model.fixed.index(name)])
        step = max(z * se[name], 1e-12)
        return _end(prof, hat, step, -1, target, None), _end(prof, hat, step, 1, target, None)
    v = best.var[name]
    hat = math.sqrt(max(v, 0.0))
    up = math.sqrt(v + z * se[name]) - hat if se[name] > 0 else max(hat, 1e-6)
    down = hat - math.sqrt(max(v - z * se[name], 0.0))
    step_hi = max(up, 1e-3 * hat, 1e-9)
    floor = 0.0
    if name in ("gt_pos", "gt_head") and data.scatter[0 if name == "gt_pos" else 1][1]:
        floor = 1e-3 * hat  # the scatter term needs a positive variance
    lo = 0.0 if hat <= floor else _end(prof, hat, max(down, 1e-3 * hat), -1, target, floor)
    return lo, _end(prof, hat, step_hi, 1, target, None)

"""The ML fit of the variances, projected Fisher scoring with L-BFGS-B as the fallback:
derivations 10 and 11 of :mod:`odokit.calibration.error_fit`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from odokit.calibration.error_fit._blocks import VARIANCE_TERMS
from odokit.calibration.error_fit._likelihood import (
    GT_SCATTER,
    SCALE,
    Data,
    Fit,
    Model,
    deviance,
    inverse_blocks,
)
from odokit.core.checks import FloatArray

__all__ = ["FISHER_TOLERANCE", "fit", "information", "start_values"]

FISHER_TOLERANCE = 1e-9  # predicted decrease of -2 log L at which scoring stops
# the smallest variance whose square is a normal float (1e-300 squared underflows to 0)
_TINY_VARIANCE = 1e-150
_MAX_ITER = 200


def information(
    data: Data, model: Model, var: dict[str, float], dinv: list[FloatArray] | None = None
) -> FloatArray | None:
    """Expected information of the free variances, -2 l scale (10a); None if V is singular.

    ``dinv``: ``D^-1`` per group at ``var``, if already computed (:func:`deviance`).
    """
    if dinv is None:
        inv = inverse_blocks(data, var)
        if inv is None:
            return None
        dinv = inv[0]
    ix = [VARIANCE_TERMS.index(k) for k in model.free]
    a = [d @ u[ix] for d, u in zip(dinv, data.units, strict=True)]  # D^-1 U_j, (F, G, m, m)
    f = sum(np.einsum("agij,bgji->ab", x, x) for x in a)
    if data.root is not None:
        w = [d @ r for d, r in zip(dinv, data.root, strict=True)]  # W = D^-1 L
        rr = w[0].shape[2]
        c = np.eye(rr) + sum(
            np.einsum("gir,gis->rs", r, x) for r, x in zip(data.root, w, strict=True)
        )
        ci = np.linalg.inv(c)
        q = [u[ix] @ x for u, x in zip(data.units, w, strict=True)]  # U_j W, (F, G, m, r)
        b = sum(np.einsum("gir,agis->ars", x, y) for x, y in zip(w, q, strict=True))
        m = sum(np.einsum("agir,bgis->abrs", y, d @ z) for y, d, z in zip(q, dinv, q, strict=True))
        f = f - 2 * np.einsum("rs,absr->ab", ci, m) + np.einsum("rs,asu,ut,btr->ab", ci, b, ci, b)
    out = np.array(f, dtype=float)
    for j, k in enumerate(model.free):
        dof = data.scatter[GT_SCATTER[k]][1] if k in GT_SCATTER and k in var else 0
        if dof:  # the scatter's share (6b); none without GT samples at rest
            out[j, j] += dof / max(var[k], _TINY_VARIANCE) ** 2
    return out


def start_values(data: Data, model: Model) -> dict[str, float]:
    """Default start: the scatter's variance for the GT terms, half the scale for others."""
    out = {}
    for k in model.free:
        ss, dof = data.scatter[GT_SCATTER[k]] if k in GT_SCATTER else (0.0, 0)
        out[k] = ss / dof if dof and ss > 0 else 0.5 * SCALE[k] ** 2
    return out


def _bounds(data: Data, model: Model) -> FloatArray:
    """Lower bounds: 0, a small positive variance for a GT term with scatter (6b)."""
    return np.array(
        [1e-16 if (k in GT_SCATTER and data.scatter[GT_SCATTER[k]][1]) else 0.0 for k in model.free]
    )


def _scoring(
    data: Data, model: Model, v0: FloatArray, lb: FloatArray
) -> tuple[FloatArray, float] | None:
    """Projected Fisher scoring (derivation 11) from ``v0``; None if it does not converge."""

    keep: dict[str, list[FloatArray]] = {}

    def evaluate(v: FloatArray) -> tuple[float, FloatArray | None]:
        var = {**model.held, **dict(zip(model.free, v.tolist(), strict=True))}
        dev, _, _, g = deviance(data, model, var, grad=True, keep=keep)
        return dev, g

    v = np.maximum(v0, lb)
    dev, g = evaluate(v)
    if not math.isfinite(dev) or g is None:
        return None
    for _ in range(_MAX_ITER):
        var = {**model.held, **dict(zip(model.free, v.tolist(), strict=True))}
        f = information(data, model, var, keep.get("dinv"))  # D^-1 of the last evaluate(v)
        if f is None:
            return None
        free = ~((v <= lb * (1 + 1e-9)) & (g > 0))
        step = np.zeros_like(v)
        if np.any(free):
            ff = f[np.ix_(free, free)]
            s = 1.0 / np.sqrt(np.maximum(np.diag(ff), 1e-300))
            step[free] = -s * (np.linalg.pinv(ff * np.outer(s, s), rcond=1e-12) @ (s * g[free]))
        decrease = -float(g @ step)
        if decrease < FISHER_TOLERANCE:
            return v, dev  # (11b)
        t = 1.0
        for _ in range(40):  # (11a)
            vn = np.maximum(v + t * step, lb)
            dn, gn = evaluate(vn)
            if math.isfinite(dn) and gn is not None and dn <= dev:
                break
            t *= 0.5
        else:
            return v, dev  # no descent along the step: at the optimum to rounding
        if dev - dn < 1e-3 * FISHER_TOLERANCE:
            return vn, dn
        v, dev, g = vn, dn, gn
    return None


def _lbfgsb(data: Data, model: Model, v0: FloatArray, lb: FloatArray) -> tuple[FloatArray, float]:
    """L-BFGS-B on the scaled variances ``v_j / scale_j^2`` (the fallback)."""
    sc = np.array([SCALE[k] ** 2 for k in model.free])

    def f(z: FloatArray) -> tuple[float, FloatArray]:
        var = {**model.held, **dict(zip(model.free, (z * sc).tolist(), strict=True))}
        dev, _, _, g = deviance(data, model, var, grad=True)
        if not math.isfinite(dev) or g is None:
            return 1e30, np.zeros_like(z)
        return dev, g * sc

    with np.errstate(all="ignore"):
        res = minimize(
            f,
            np.maximum(v0, lb * 10) / sc,
            jac=True,
            method="L-BFGS-B",
            bounds=[(b / s, None) for b, s in zip(lb, sc, strict=True)],
            options={"maxiter": 500, "ftol": 1e-14, "gtol": 1e-8},
        )
    return np.asarray(res.x) * sc, float(res.fun)


def fit(
    data: Data, model: Model, start: dict[str, float] | None = None, *, quick: bool = False
) -> Fit:
    """ML estimates of the free variances (derivation 11).

    Started from ``start`` (variances) and, unless ``quick``, also from
    :func:`start_values`; the better optimum is kept.
    """
    lb = _bounds(data, model)
    default = start_values(data, model)
    starts = []
    if start:
        starts.append(np.array([start.get(k, default[k]) for k in model.free]))
    if not (quick and start):
        starts.append(np.array([default[k] for k in model.free]))
    best: tuple[FloatArray, float] | None = None
    for v0 in starts if model.free else []:
        res = _scoring(data, model, v0, lb) or _lbfgsb(data, model, v0, lb)
        if best is None or res[1] < best[1]:
            best = res
    var = dict(model.held)
    if best is not None:
        var.update(dict(zip(model.free, best[0].tolist(), strict=True)))
    dev, beta, bcov, _ = deviance(data, model, var)
    return Fit(model, var, beta, bcov, dev)

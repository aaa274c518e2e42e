"""The likelihood of the stacked standstill errors and its gradient: derivation 6 of
:mod:`odokit.calibration.error_fit`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from odokit.calibration.error_fit._blocks import FIXED_EFFECTS, VARIANCE_TERMS, Block
from odokit.core.checks import FloatArray

__all__ = ["GT_SCATTER", "SCALE", "Data", "Fit", "Model", "deviance", "inverse_blocks", "stack"]

# typical standard deviation of every term, for the optimiser's variable scaling (SI units)
SCALE = {
    "k_left": 1e-3,
    "k_right": 1e-3,
    "along": 1e-3,
    "turn_along": 1e-3,
    "turn_heading": 3e-3,
    "gt_pos": 1e-3,
    "gt_head": 3e-3,
    "tau": 0.02,
}
_JITTER = 1e-14  # added to the diagonal of every run's covariance, m^2 or rad^2
_LOG_2PI = math.log(2 * math.pi)
GT_SCATTER = {"gt_pos": 0, "gt_head": 1}  # index into Data.scatter


@dataclass(frozen=True)
class Data:
    """Runs stacked by their number of rows ``m`` (3 per observed point).

    ``units[g]`` (T, G, m, m) the unit covariances of ``VARIANCE_TERMS`` (T of them),
    ``y[g]`` (G, m), ``x[g]`` (G, m, 3), ``root[g]``
    (G, m, r) the calibration term's root ``J Sigma_cal^(1/2)`` (or None); ``scatter`` the
    GT sums of squares at rest and their degrees of freedom ``((SS_xy, dof_xy),
    (SS_th, dof_th))``; ``where[i]`` the (group, position) of run ``i``.
    """

    units: list[FloatArray]
    y: list[FloatArray]
    x: list[FloatArray]
    root: list[FloatArray] | None
    scatter: tuple[tuple[float, int], tuple[float, int]]
    where: list[tuple[int, int]]
    n: int


def stack(blocks: Sequence[Block], calibration_cov: FloatArray | None) -> Data:
    """Group the runs' blocks by size; the calibration covariance as its root (6e)."""
    sizes = sorted({b.size for b in blocks})
    members: list[list[Block]] = [[] for _ in sizes]
    where = []
    for b in blocks:
        g = sizes.index(b.size)
        where.append((g, len(members[g])))
        members[g].append(b)
    units = [np.stack([np.stack([b.units[k] for b in m]) for k in VARIANCE_TERMS]) for m in members]
    root = None
    if calibration_cov is not None:
        lam, vec = np.linalg.eigh(calibration_cov)
        keep = lam > 1e-12 * float(lam.max())
        if lam.max() > 0 and np.any(keep):
            half = vec[:, keep] * np.sqrt(lam[keep])
            root = [np.stack([b.jsys @ half for b in m]) for m in members]
    ss = np.sum([b.ss for b in blocks], axis=0)
    dof = int(sum(b.dof for b in blocks))
    return Data(
        units,
        [np.stack([b.y for b in m]) for m in members],
        [np.stack([b.x for b in m]) for m in members],
        root,
        ((float(ss[0] + ss[1]), 2 * dof), (float(ss[2]), dof)),
        where,
        int(sum(b.size for b in blocks)),
    )


@dataclass(frozen=True)
class Model:
    """Free variance terms, fixed effects, and terms held at a value.

    ``held`` maps variance terms to a variance held fixed; ``offset`` fixed effects to a
    value held fixed (their columns move to the observations).
    """

    free: tuple[str, ...]
    fixed: tuple[str, ...] = ()
    held: dict[str, float] = field(default_factory=dict)
    offset: dict[str, float] = field(default_factory=dict)

    @property
    def n_params(self) -> int:
        return len(self.free) + len(self.fixed)


@dataclass(frozen=True)
class Fit:
    """ML estimates: variances by term, fixed effects and their covariance, -2 log L."""

    model: Model
    var: dict[str, float]
    beta: FloatArray
    beta_cov: FloatArray
    deviance: float

    @property
    def sd(self) -> dict[str, float]:
        return {k: math.sqrt(max(v, 0.0)) for k, v in self.var.items()}


_INF: tuple[float, FloatArray, FloatArray, FloatArray | None] = (
    math.inf,
    np.zeros(0),
    np.zeros((0, 0)),
    None,
)


def _weights(var: dict[str, float]) -> FloatArray:
    return np.array([var.get(k, 0.0) for k in VARIANCE_TERMS])


def inverse_blocks(data: Data, var: dict[str, float]) -> tuple[list[FloatArray], float] | None:
    """``D^-1`` per group and ``log|D|``; None where a block is not positive definite."""
    dinv: list[FloatArray] = []
    logdet = 0.0
    v = _weights(var)
    for u in data.units:
        d = np.tensordot(v, u, axes=1) + _JITTER * np.eye(u.shape[2])
        try:
            c = np.linalg.cholesky(d)
            inv = np.linalg.inv(d)  # may fail where a factor's rounding let cholesky pass
        except np.linalg.LinAlgError:
            return None
        logdet += 2.0 * float(np.log(np.diagonal(c, axis1=1, axis2=2)).sum())
        dinv.append(np.asarray(inv, dtype=np.float64))
    return dinv, logdet


def _observations(data: Data, model: Model) -> list[FloatArray]:
    """Per group (G, m, 1 + p): the observations less the held offsets, then X."""
    cols = [FIXED_EFFECTS.index(f) for f in model.fixed]
    off = np.zeros(len(FIXED_EFFECTS))
    for f, val in model.offset.items():
        off[FIXED_EFFECTS.index(f)] = val
    return [
        np.concatenate([(y - x @ off)[:, :, None], x[:, :, cols]], axis=2)
        for y, x in zip(data.y, data.x, strict=True)
    ]


def deviance(
    data: Data,
    model: Model,
    var: dict[str, float],
    grad: bool = False,
    keep: dict[str, list[FloatArray]] | None = None,
) -> tuple[float, FloatArray, FloatArray, FloatArray | None]:
    """``-2 log L`` (6a, 6b) with the fixed effects profiled out, the GLS estimate and its
    covariance, and optionally the gradient w.r.t. the free variances (6c, 6d).

    ``keep``: a dict that receives ``D^-1`` per group as ``"dinv"`` (for the information).
    """
    scatter = [(k, ss, dof) for k, (ss, dof) in zip(GT_SCATTER, data.scatter, strict=True)]
    scatter = [(k, ss, dof) for k, ss, dof in scatter if dof and k in var]  # (6b) terms used
    if any(var[k] <= 0.0 for k, _, _ in scatter):
        return _INF
    inv = inverse_blocks(data, var)
    if inv is None:
        return _INF
    dinv, logdet = inv
    if keep is not None:
        keep["dinv"] = dinv
    z = _observations(data, model)
    dz = [a @ b for a, b in zip(dinv, z, strict=True)]
    h = None
    if data.root is not None:  # Woodbury (6e)
        dl = [a @ b for a, b in zip(dinv, data.root, strict=True)]
        cmat = np.eye(data.root[0].shape[2]) + sum(
            np.einsum("gir,gis->rs", a, b) for a, b in zip(data.root, dl, strict=True)
        )
        sign, ld = np.linalg.slogdet(cmat)
        if sign <= 0:
            return _INF
        logdet += float(ld)
        cinv = np.linalg.inv(cmat)
        t = cinv @ sum(np.einsum("gir,gic->rc", a, b) for a, b in zip(dl, z, strict=True))
        dz = [a - b @ t for a, b in zip(dz, dl, strict=True)]
        h = [b @ cinv @ b.transpose(0, 2, 1) for b in dl]  # D^-1 L C^-1 L^T D^-1 (6f)
    # dz = V^-1 [y, X]; the Gram matrix [y, X]^T V^-1 [y, X]
    gram = np.asarray(sum(np.einsum("gic,gid->cd", a, b) for a, b in zip(z, dz, strict=True)))
    p = len(model.fixed)
    beta, bcov = np.zeros(p), np.zeros((p, p))
    quad = float(gram[0, 0])
    if p:
        a = gram[1:, 1:]
        if not np.all(np.isfinite(a)) or np.linalg.cond(a) > 1e12:
            return _INF  # a fixed effect these runs do not identify
        bcov = np.linalg.inv(a)
        beta = bcov @ gram[1:, 0]  # GLS
        quad = float(gram[0, 0] - gram[0, 1:] @ beta)
    dev = logdet + quad + data.n * _LOG_2PI  # (6a)
    for k, ss, dof in scatter:
        dev += dof * (_LOG_2PI + math.log(var[k])) + ss / var[k]  # (6b)
    if not grad:
        return dev, beta, bcov, None
    w = [a[:, :, 0] - a[:, :, 1:] @ beta for a in dz]  # V^-1 r
    vinv = dinv if h is None else [a - b for a, b in zip(dinv, h, strict=True)]
    g = np.zeros(len(VARIANCE_TERMS))
    for a, u, wg in zip(vinv, data.units, w, strict=True):
        uw = u @ wg[None, :, :, None]  # (T, G, m, 1)
        g += np.einsum("gij,tgij->t", a, u) - np.einsum("gi,tgi->t", wg, uw[..., 0])  # (6c)
    for k, ss, dof in scatter:
        g[VARIANCE_TERMS.index(k)] += dof / var[k] - ss / var[k] ** 2  # (6d)
    return dev, beta, bcov, g[[VARIANCE_TERMS.index(k) for k in model.free]]

"""The windows' Gaussian likelihood in the noise terms' variances, its gradient and
expected information, projected Fisher scoring and profile intervals (derivations 6-8 of
:mod:`odokit.calibration.drive_fit`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from odokit.core.checks import FloatArray
from odokit.core.stats import CHI2_1DOF_95

__all__ = [
    "Block",
    "derivatives",
    "deviance",
    "held_in",
    "minimize",
    "profile_interval",
    "stack_chunks",
    "variance_cov",
]

_TOLERANCE = 1e-6  # stop scoring when -2 log L decreases by less (of the 3.84 of an interval)
_ITERATIONS = 100
_PROFILE_TOLERANCE = 1e-4  # the same at a profile point
_XTOL = 1e-2  # an interval's end to this fraction of the variance's standard error
_NULL = 1e-10  # eigenvalue of the diagonally scaled information below which: not reached


@dataclass(frozen=True)
class Block:
    """Chunks of windows, stacked (G of them), each padded to the largest size ``m``:
    residuals ``e`` (G, m), the unit covariances ``units`` (J, G, m, m) (block diagonal:
    windows share no reading, but for a compass's, eq. 3b) and ``fixed`` (G, m, m), the
    ground truth's (eq. 4). Chunks are independent. ``padding`` rows in all: there ``e``
    and ``units`` are 0 and ``fixed`` the identity, which adds nothing to ``-2 log L``
    (``log 1 = 0``, ``e = 0``) nor to its derivatives (``U_j = 0``)."""

    e: FloatArray
    units: FloatArray
    fixed: FloatArray
    padding: int = 0

    @property
    def windows(self) -> int:
        return int((self.e.size - self.padding) // 3)

    @property
    def fixed_trace(self) -> float:
        """``tr G`` of the chunks, the padding's identity left out."""
        return float(np.einsum("gaa->", self.fixed)) - self.padding

    def cov(self, v: FloatArray) -> FloatArray:
        """``V = fixed + sum_j v_j U_j`` (eq. 6), (G, m, m)."""
        out: FloatArray = self.fixed + np.einsum("j,jgab->gab", v, self.units)
        return out


def stack_chunks(
    chunks: Sequence[tuple[FloatArray, FloatArray, FloatArray]],
) -> list[Block]:
    """Chunks ``(e (m,), units (J, m, m), fixed (m, m))`` padded into one block (one
    batch of linear algebra for all: chunks differ in size only at a run's end)."""
    m = max(c[0].size for c in chunks)
    g, j = len(chunks), chunks[0][1].shape[0]
    e, units = np.zeros((g, m)), np.zeros((j, g, m, m))
    fixed = np.broadcast_to(np.eye(m), (g, m, m)).copy()
    for k, (ek, uk, fk) in enumerate(chunks):
        size = ek.size
        e[k, :size], units[:, k, :size, :size], fixed[k, :size, :size] = ek, uk, fk
    return [Block(e, units, fixed, g * m - sum(c[0].size for c in chunks))]


def _factor(b: Block, v: FloatArray, cov: FloatArray | None = None) -> FloatArray | None:
    """The Cholesky factors of ``V`` (``cov`` when the caller has it), None if singular."""
    try:
        chol = np.asarray(np.linalg.cholesky(b.cov(v) if cov is None else cov), dtype=float)
    except np.linalg.LinAlgError:
        return None
    return chol if np.all(np.diagonal(chol, axis1=1, axis2=2) > 0) else None


def deviance(blocks: Sequence[Block], v: FloatArray) -> float:
    """``-2 log L`` without its constant (eq. 6a); inf where a ``V`` is not positive definite."""
    total = 0.0
    for b in blocks:
        chol = _factor(b, v)
        if chol is None:
            return math.inf
        z = np.linalg.solve(chol, b.e[..., None])
        total += 2.0 * float(np.log(np.diagonal(chol, axis1=1, axis2=2)).sum())
        total += float(np.sum(z * z))
    return total


def derivatives(
    blocks: Sequence[Block], v: FloatArray
) -> tuple[float, FloatArray, FloatArray, FloatArray] | None:
    """``-2 log L``, its gradient ``tr(V^-1 U_j) - w^T U_j w`` (6b), the expected
    information ``F_jk = tr(V^-1 U_j V^-1 U_k)`` (6c) and the Hessian
    ``-F_jk + 2 w^T U_j V^-1 U_k w`` (6d), ``w = V^-1 e``; None where a ``V`` is singular.
    With ``V = L L^T``: ``tr(V^-1 U_j) = tr(K_j)`` and ``F_jk = sum(K_j * K_k)`` for the
    symmetric ``K_j = L^-1 U_j L^-T``; ``w^T U_j V^-1 U_k w = q_j . q_k``, ``q_j = L^-1 U_j w``."""
    dev, n = 0.0, v.size
    grad, info, outer = np.zeros(n), np.zeros((n, n)), np.zeros((n, n))
    for b in blocks:
        chol = _factor(b, v)
        if chol is None:
            return None
        li = np.linalg.inv(chol)  # L^-1, (G, m, m)
        z = np.einsum("gab,gb->ga", li, b.e)
        wv = np.einsum("gba,gb->ga", li, z)  # w = L^-T L^-1 e
        dev += 2.0 * float(np.log(np.diagonal(chol, axis1=1, axis2=2)).sum())
        dev += float(np.sum(z * z))
        k = li @ b.units @ np.swapaxes(li, 1, 2)  # K_j, (J, G, m, m)
        y = np.einsum("jgab,gb->jga", b.units, wv)  # U_j w
        q = np.einsum("gab,jgb->jga", li, y).reshape(n, -1)
        grad += np.einsum("jgaa->j", k) - np.einsum("ga,jga->j", wv, y)
        flat = k.reshape(n, -1)
        info += flat @ flat.T
        outer += q @ q.T
    info = 0.5 * (info + info.T)
    return dev, grad, info, 2.0 * (0.5 * (outer + outer.T)) - info


def _step(g: FloatArray, f: FloatArray, h: FloatArray) -> FloatArray:
    """Newton's step on the Hessian ``h`` where it is positive definite, else Fisher
    scoring's on the information ``f`` (eq. 7)."""
    try:
        np.linalg.cholesky(h)
        newton = np.asarray(-np.linalg.solve(h, g), dtype=float)
        return newton
    except np.linalg.LinAlgError:
        scoring = np.asarray(-np.linalg.lstsq(f, g, rcond=1e-12)[0], dtype=float)
        return scoring


def held_in(blocks: Sequence[Block], v: FloatArray, keep: np.ndarray) -> list[Block]:
    """The blocks with only the terms ``keep`` left variable: the others' ``v_j U_j``
    folded into ``fixed`` (the same ``V``, eq. 6, from fewer terms)."""
    if keep.all():
        return list(blocks)
    out = []
    for b in blocks:
        fixed = b.fixed + np.einsum("j,jgab->gab", v[~keep], b.units[~keep])
        out.append(Block(b.e, b.units[keep], fixed, b.padding))
    return out


def minimize(
    blocks: Sequence[Block], v0: FloatArray, free: np.ndarray, tol: float = _TOLERANCE
) -> tuple[FloatArray, float]:
    """Projected Newton (Fisher scoring where the Hessian is not positive definite) of
    ``-2 log L`` over the ``free`` variances, each >= 0 (eq. 7): terms on their bound with
    the gradient pointing out are held; the step of the others is projected on the bounds
    and halved until it descends. The terms held throughout are folded into ``fixed``."""
    v = np.where(free, np.maximum(v0, 0.0), v0)
    idx = np.flatnonzero(free)
    red = held_in(blocks, v, free)
    x = v[idx]
    dev = deviance(red, x)
    if idx.size == 0:
        return v, dev
    for _ in range(_ITERATIONS):
        got = derivatives(red, x)
        if got is None:
            break
        dev, g, f, h = got
        move = np.flatnonzero(~((x <= 0.0) & (g > 0.0)))
        if move.size == 0:
            break
        step = np.zeros_like(x)
        step[move] = _step(g[move], f[np.ix_(move, move)], h[np.ix_(move, move)])
        t, new, dn = 1.0, x, math.inf
        while t > 1e-8:
            new = np.maximum(x + t * step, 0.0)
            dn = deviance(red, new)
            if dn <= dev:
                break
            t *= 0.5
        if not dn <= dev:
            break
        x, done = new, dev - dn < tol
        dev = dn
        if done:
            break
    v[idx] = x
    return v, dev


def variance_cov(info: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``Cov(v) = 2 F^-1`` on the directions the information reaches, and a basis of
    those it does not (eigenvalues below ``_NULL`` of the largest, diagonally scaled)."""
    d = np.sqrt(np.maximum(np.diag(info), 0.0))
    d = np.where(d > 0, d, 1.0)
    lam, vec = np.linalg.eigh(info / np.outer(d, d))
    top = float(lam.max()) if lam.size else 0.0
    ok = lam > _NULL * top if top > 0 else np.zeros(lam.size, bool)
    inv = (vec[:, ok] / lam[ok]) @ vec[:, ok].T
    return 2.0 * inv / np.outer(d, d), vec[:, ~ok] / d[:, None]


def profile_interval(
    blocks: Sequence[Block],
    v_hat: FloatArray,
    dev_hat: float,
    j: int,
    free: np.ndarray,
    info: FloatArray,
    threshold: float = CHI2_1DOF_95,
) -> tuple[float, float]:
    """The profile-likelihood interval of variance ``j`` (eq. 8): where
    ``min_others -2 log L - (-2 log L_hat) <= threshold``; lower end 0 when 0 is inside;
    upper end inf when none is found below ``1e6`` times the estimate plus its se.
    Each profile point starts the others from their linear response to ``v_j``,
    ``-F_oo^-1 F_oj`` (8a), from the information ``info`` at the estimate."""
    held = free.copy()
    held[j] = False
    others = np.flatnonzero(held)
    slope = np.zeros_like(v_hat)
    if others.size:
        slope[others] = -np.linalg.lstsq(
            info[np.ix_(others, others)], info[others, j], rcond=1e-12
        )[0]
    inv = np.linalg.pinv(info[np.ix_(np.flatnonzero(free), np.flatnonzero(free))])
    pos = int(np.flatnonzero(np.flatnonzero(free) == j)[0])
    se = math.sqrt(max(2.0 * float(inv[pos, pos]), 0.0))
    scale = se if math.isfinite(se) and se > 0 else max(v_hat[j], 1e-12)
    xtol = _XTOL * scale

    def root(c: float) -> float:  # signed root of the excess deviance, minus its target
        v = np.where(held, np.maximum(v_hat + slope * (c - v_hat[j]), 0.0), v_hat)
        v[j] = c
        _, d = minimize(blocks, v, held, _PROFILE_TOLERANCE)
        return math.sqrt(max(d - dev_hat, 0.0)) - math.sqrt(threshold)

    lo = 0.0 if v_hat[j] <= 0 else _end(root, v_hat[j], -1, scale, xtol)
    return lo, _end(root, v_hat[j], 1, scale, xtol)


def _end(root: Callable[[float], float], v0: float, side: int, scale: float, xtol: float) -> float:
    """Where ``root`` (-1.96 at ``v0``, growing away from it, nearly linearly) crosses 0 on
    ``side`` (8b): from the Wald point, extrapolated until bracketed, then inverse
    quadratic interpolation through the last three points (8d) where it falls inside the
    bracket, else the Illinois method (8c). The lower end is 0 when ``root(0) <= 0``; the
    upper inf when the crossing lies beyond ``1e6 (v0 + scale)``."""
    a, fa = v0, -1.959963984540054
    seen = [(a, fa)]  # every point evaluated, its true value (Illinois halves fa, fb)
    b = v0 + side * 1.959963984540054 * scale
    if side < 0 and b <= 0.0:
        b = 0.0
    fb = root(b)
    seen.append((b, fb))
    while fb <= 0.0:
        if side < 0 and b <= 0.0:
            return 0.0
        step = (b - a) * min(max(-fb / max(fb - fa, 1e-12), 0.5), 10.0) * 1.1
        a, fa, b = b, fb, b + step
        if side < 0:
            b = max(b, 0.0)
        elif b > 1e6 * (v0 + scale):
            return math.inf
        fb = root(b)
        seen.append((b, fb))
    side_kept = 0
    for _ in range(60):
        if abs(b - a) <= xtol:
            break
        c = _inverse_quadratic(*seen[-3:]) if len(seen) >= 3 else math.nan  # (8d)
        if not min(a, b) < c < max(a, b):  # (8c)
            c = b - fb * (b - a) / (fb - fa) if math.isfinite(fb) else 0.5 * (a + b)
        fc = root(c)
        seen.append((c, fc))
        if fc > 0:
            b, fb = c, fc
            if side_kept == -1:
                fa *= 0.5
            side_kept = -1
        else:
            a, fa = c, fc
            if side_kept == 1:
                fb *= 0.5
            side_kept = 1
        if abs(fc) < 1e-3:
            return float(c)
    return float(0.5 * (a + b))


def _inverse_quadratic(
    p: tuple[float, float], q: tuple[float, float], r: tuple[float, float]
) -> float:
    """Where the quadratic ``x(f)`` through three points is at ``f = 0`` (8d); nan when two
    share an ``f`` (or one is not finite)."""
    (x0, f0), (x1, f1), (x2, f2) = p, q, r
    if not all(map(math.isfinite, (f0, f1, f2))) or len({f0, f1, f2}) < 3:
        return math.nan
    return (
        x0 * f1 * f2 / ((f0 - f1) * (f0 - f2))
        + x1 * f0 * f2 / ((f1 - f0) * (f1 - f2))
        + x2 * f0 * f1 / ((f2 - f0) * (f2 - f1))
    )

"""Monte Carlo check of the joint covariance.

Part of the prototype indexed by :mod:`standstill` (its docstring has the derivations).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from standstill_sources import F, TurnSlip, joint_from_history

from odokit.core.error_model import WheelNoise as WheelRandomWalk
from odokit.core.kelly import Trajectory, propagate
from odokit.core.kinematics import integrate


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

    add(np.full(200, 0.005), np.full(200, 0.005))
    stop()
    n = int(round(math.pi / 2 / 0.05))
    w = math.pi / 2 / n * b / 2
    add(np.full(n, -w), np.full(n, w))
    stop()
    r, ds = 0.5, 0.005
    dth = ds / r
    add(np.full(200, ds - dth * b / 2), np.full(200, ds + dth * b / 2))
    stop()
    n = int(round(math.pi / 0.05))
    w = math.pi / n * b / 2
    add(np.full(n, w), np.full(n, -w))
    stop()
    dl = np.concatenate([s[0] for s in seg])
    dr = np.concatenate([s[1] for s in seg])
    return dl, dr, np.array(stops)


def monte_carlo_cross_check(
    k_left: float = 2e-3,
    k_right: float = 1.5e-3,
    turn: float = 5e-3,
    reps: int = 20000,
    seed: int = 0,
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

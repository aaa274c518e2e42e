"""Clock offsets between the ground truth and the encoders of one run (section 1).

Part of the prototype indexed by :mod:`model` (its docstring has the derivations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from odokit.core.kinematics import integrate
from odokit.core.robot import DiffDrive
from odokit.io.optiodom import OptiOdomRun

F = NDArray[np.float64]
CHI2_1_95 = 3.841458820694124
CHI2_3_95 = 7.814727903251178
DT = 0.05


@dataclass(frozen=True)
class ClockOffset:
    """Clock offset of one run: ``gt(t) ~ odometry(t - tau)`` (tau > 0: ground truth lags).

    ``se`` is the curvature standard error (inflated for the smoothing of the rates);
    ``first``, ``second`` the estimates from each half of the run (a drift indicator).
    """

    tau: float
    se: float
    first: float
    second: float
    rate: float = 0.0  # clock-rate mismatch: shift(t) = tau + rate (t - t_mid)
    t_mid: float = 0.0


def _rates(t: F, p: F, h: int) -> tuple[F, F, F]:
    """Speed and heading rate by central differences over +-h samples, at ``t[h:-h]``."""
    d = p[2 * h :] - p[: -2 * h]
    span = t[2 * h :] - t[: -2 * h]
    return t[h:-h], np.hypot(d[:, 0], d[:, 1]) / span, d[:, 2] / span


def _shift_sse(
    tau: float, tm: F, vg: F, wg: F, vo: F, wo: F, idx: F, rate: float = 0.0, tc: float = 0.0
) -> float:
    """Normalised SSE of the ground truth's rates against odometry's shifted by ``tau``.

    ``S(tau) = sum_k [(v_g - a v_o(t - tau))^2 / var v_g + (w_g - b w_o(t - tau))^2 / var
    w_g]`` over the samples ``idx`` whose shifted time lies inside the run, with the scales
    ``a``, ``b`` refitted by least squares (they absorb calibration scale errors), divided
    by the number of samples used (so shifts that lose samples are not favoured).
    """
    ts = tm[idx] - tau - rate * (tm[idx] - tc)
    ok = (ts >= tm[0]) & (ts <= tm[-1])
    if ok.sum() < 10:
        return math.inf
    ts = ts[ok]
    total = 0.0
    for g, o in ((vg, vo), (wg, wo)):
        y = g[idx][ok]
        x = np.interp(ts, tm, o)
        var = float(np.var(g[idx])) + 1e-12
        sxx = float(x @ x)
        a = float(x @ y) / sxx if sxx > 0 else 0.0
        total += float(np.sum((y - a * x) ** 2)) / var
    return total / ok.sum()


def _argmin_shift(
    tm: F, vg: F, wg: F, vo: F, wo: F, idx: F, max_shift: float, step: float
) -> tuple[float, float, float]:
    """Grid search then a parabola through the best three points; returns (tau, S, S'')."""
    grid = np.arange(-max_shift, max_shift + 0.5 * step, step)
    s = np.array([_shift_sse(float(g), tm, vg, wg, vo, wo, idx) for g in grid])
    k = int(np.argmin(s))
    if 0 < k < grid.size - 1 and np.all(np.isfinite(s[k - 1 : k + 2])):
        s0, s1, s2 = s[k - 1], s[k], s[k + 1]
        curv = (s0 - 2 * s1 + s2) / step**2
        off = 0.5 * (s0 - s2) / (s0 - 2 * s1 + s2) * step if curv > 0 else 0.0
        return float(grid[k] + off), float(s1), float(curv)
    return float(grid[k]), float(s[k]), 0.0


def estimate_clock_offset(
    run: OptiOdomRun,
    robot: DiffDrive,
    *,
    max_shift: float = 1.0,
    step: float = 0.005,
    half: int = 2,
) -> ClockOffset:
    """Least-squares sub-sample shift between ground truth and encoder rates.

    Parameters
    ----------
    run : a run with ground truth
    robot : parameters converting ticks to wheel distances
    max_shift : largest |tau| searched, s
    step : grid step, s (refined by a parabola)
    half : half-width of the central differences, samples

    Returns
    -------
    ClockOffset

    Notes
    -----
    Speed and heading rate are both used: heading rate alone is flat on straight lines and
    on circles; speed changes at every start and stop. Standard error: for a least-squares
    criterion ``S`` normalised per sample, ``var(tau) ~ 2 s2 / (n S'')`` with ``s2 = S_min /
    2`` (two normalised series) and ``n`` the samples used, inflated by ``sqrt(2 half + 1)``
    because central differences over ``2 half + 1`` samples correlate neighbours.
    """
    dl, dr = run.wheel_distances(robot)
    odo = integrate(dl, dr, robot.wheel_base)
    tm, vg, wg = _rates(run.t, run.gt, half)
    _, vo, wo = _rates(run.t, odo, half)
    n = tm.size
    idx_all = np.arange(n)
    tau, smin, curv = _argmin_shift(tm, vg, wg, vo, wo, idx_all, max_shift, step)
    first = _argmin_shift(tm, vg, wg, vo, wo, idx_all[: n // 2], max_shift, step)[0]
    second = _argmin_shift(tm, vg, wg, vo, wo, idx_all[n // 2 :], max_shift, step)[0]
    se = math.inf
    if curv > 0:
        se = math.sqrt(2 * (smin / 2) / (n * curv) * (2 * half + 1))
    # joint offset and rate: start from the half-run estimates, refine (Nelder-Mead)
    tc = 0.5 * (tm[0] + tm[-1])
    sep = 0.5 * (tm[-1] - tm[0])
    rate0 = (second - first) / sep if sep > 0 else 0.0
    res = minimize(
        lambda z: _shift_sse(z[0], tm, vg, wg, vo, wo, idx_all, z[1] * 1e-3, tc),
        np.array([tau, 1e3 * rate0]),
        method="Nelder-Mead",
        options={"xatol": 1e-5, "fatol": 1e-9},
    )
    if res.fun <= _shift_sse(tau, tm, vg, wg, vo, wo, idx_all, 0.0, tc):
        return ClockOffset(float(res.x[0]), se, first, second, float(res.x[1]) * 1e-3, tc)
    return ClockOffset(tau, se, first, second, 0.0, tc)


def aligned_ground_truth(run: OptiOdomRun, tau: float, rate: float = 0.0, tc: float = 0.0) -> F:
    """Ground truth at the encoders' instants: ``gt(t + tau + rate (t - tc))`` (linear
    interpolation, held constant beyond the ends -- the robot is at rest there)."""
    ts = run.t + tau + rate * (run.t - tc)
    return np.stack([np.interp(ts, run.t, run.gt[:, j]) for j in range(3)], axis=1)

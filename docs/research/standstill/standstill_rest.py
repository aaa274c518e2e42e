"""Standstill points, the ground truth's scatter at rest and the start velocity.

Part of the prototype indexed by :mod:`standstill` (its docstring has the derivations).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from standstill_sources import F

from odokit.io.optiodom import OptiOdomRun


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

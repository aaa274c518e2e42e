"""Windowed relative poses: the error-model fit's points along the motion (``every``).

Notation as in :mod:`odokit.calibration._fit_blocks`. Observed points ``i_1 < ... < i_K``
(the grid of ``every`` seconds, the standstill midpoints, the end) cut a run into windows
``(i_{j-1}, i_j]``, ``i_0`` the origin. Each window is observed as the relative pose of its
end seen from its start (:func:`odokit.core.relative.relative_pose`), the GT's in the GT's
frame against the odometry's in the odometry's:
``r_j = rel(g_{j-1}, g_j) - rel(o_{j-1}, o_j)`` (heading wrapped).

Derivation 12. To first order ``r_j = A_j (e_j - Phi(t_j, t_{j-1}) e_{j-1})``, with
``A_j = diag(R(theta_{j-1})^T, 1)`` and ``e_0 = 0``: the error of window ``j`` is the input
errors inside it (``w(t_{j-1}, t_j)`` of derivation 1) seen in the frame of its start. So
with ``r = T e``, every unit covariance is ``T U T^T`` (block diagonal for the robot's
sources: windows do not share input errors; the GT noise couples neighbouring windows and
the origin's GT noise cancels), the fixed-effect columns ``T X`` and the systematic
sensitivities ``T J``. The observations themselves are not ``T e``: the relative poses are
taken from the poses, so a heading error accumulated before a window does not enter it.
That is why windows, not the world-frame errors at the same points, are fitted: with a point
every second, 24 synthetic runs at end heading spreads of 0.06-0.12 rad, the world-frame
errors give ``k_left`` 10 % high and 55 % coverage (its first-order cross-covariances are not
good enough once the points carry ten times the end points' information); see
``docs/research/trajectory_windows/``.
"""

from __future__ import annotations

import numpy as np

from odokit.calibration._fit_blocks import Block
from odokit.core.checks import FloatArray
from odokit.core.kelly import transition_matrix
from odokit.core.relative import relative_pose
from odokit.core.stats import wrap_angle

__all__ = ["window_map", "windowed"]


def window_map(odo: FloatArray) -> FloatArray:
    """``T`` of derivation 12, (3K, 3K), from the odometry poses at the origin and at the K
    observed points, (K + 1, 3)."""
    k = odo.shape[0] - 1
    out = np.zeros((3 * k, 3 * k))
    for j in range(k):
        c, s = np.cos(odo[j, 2]), np.sin(odo[j, 2])
        a = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # diag(R^T, 1)
        out[3 * j : 3 * j + 3, 3 * j : 3 * j + 3] = a
        if j > 0:
            out[3 * j : 3 * j + 3, 3 * j - 3 : 3 * j] = -a @ transition_matrix(odo[j + 1], odo[j])
    return out


def windowed(block: Block) -> Block:
    """The block of a run's windowed relative poses (derivation 12) from its world-frame
    block at the same points (:func:`odokit.calibration._fit_blocks.build_block`)."""
    odo, gt = block.odo, block.gt
    r = relative_pose(gt[:-1], gt[1:]) - relative_pose(odo[:-1], odo[1:])
    r[:, 2] = wrap_angle(r[:, 2])
    t = window_map(odo)
    units = {name: t @ u @ t.T for name, u in block.units.items()}
    return Block(
        block.idx,
        r.ravel(),
        {name: 0.5 * (u + u.T) for name, u in units.items()},
        t @ block.jsys,
        t @ block.x,
        block.ss,
        block.dof,
        odo,
        gt,
    )

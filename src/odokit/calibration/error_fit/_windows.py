"""Windowed relative poses, the fit's points along the motion (``every``): derivation 12
of :mod:`odokit.calibration.error_fit`.
"""

from __future__ import annotations

import numpy as np

from odokit.calibration.error_fit._blocks import Block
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
    block at the same points (:func:`odokit.calibration.error_fit._blocks.build_block`)."""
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

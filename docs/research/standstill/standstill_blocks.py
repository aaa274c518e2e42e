"""Per-run blocks of the standstill likelihood.

Part of the prototype indexed by :mod:`standstill` (its docstring has the derivations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from standstill_rest import standstill_points, standstill_scatter, start_velocity
from standstill_sources import F, joint_from_history, phi, unit_sources, wrap

from odokit.core.kelly import Trajectory, propagate
from odokit.core.robot import DiffDrive
from odokit.core.systematic import sensitivities
from odokit.io.optiodom import OptiOdomRun


@dataclass
class RunBlock:
    """Everything the likelihood needs from one run, at unit scale.

    Attributes
    ----------
    name, set_id, kind : identifiers (kind: square, circular, line, turn)
    idx : (K,) pose indices of the standstill points
    y : (3K,) errors GT - odometry (heading wrapped)
    units : name -> (3K, 3K) unit covariance of a within-run variance term
    jsys : (3K, 3) sensitivity to the relative parameters
    x : (3K, 3) fixed-effect columns: start-clock mean (s), lever arm x, y (m)
    """

    name: str
    set_id: str
    kind: str
    idx: NDArray[np.int64]
    y: F
    units: dict[str, F]
    jsys: F
    x: F
    odo: F = field(default_factory=lambda: np.zeros((0, 3)))
    ss: F = field(default_factory=lambda: np.zeros(3))  # GT scatter at rest: sums of squares
    ss_dof: int = 0  # their degrees of freedom (per coordinate)


def run_kind(kind: str, run: OptiOdomRun) -> str:
    """square / circular / line / turn (ivanjko runs split by their total turn)."""
    if kind != "ivanjko":
        return kind
    return "turn" if abs(run.gt[-1, 2]) > 1.0 else "line"


def build_run(run: OptiOdomRun, robot: DiffDrive, set_id: str, kind: str) -> RunBlock:
    """Standstill errors and unit matrices of one run (derivations 1-5)."""
    dl, dr = run.wheel_distances(robot)
    traj = Trajectory.from_wheels(dl, dr, robot.wheel_base, dt=np.diff(run.t))
    odo = traj.poses
    idx = standstill_points(run)
    if idx.size == 0:  # fall back to the last pose (the robot is at rest there)
        idx = np.array([odo.shape[0] - 1])
    k = idx.size
    e = run.gt[idx] - odo[idx]
    e[:, 2] = wrap(e[:, 2])
    units: dict[str, F] = {}
    for name, src in unit_sources().items():
        covs = propagate(traj, src).covs
        units[name] = joint_from_history(np.asarray(covs[idx]), odo[idx])
    # GT noise (derivation 2)
    ph0 = np.concatenate([phi(odo[i], odo[0]) for i in idx])  # (3K, 3)
    for name, dg in (("gt_pos", np.diag([1.0, 1.0, 0.0])), ("gt_head", np.diag([0.0, 0.0, 1.0]))):
        units[name] = np.kron(np.eye(k), dg) + ph0 @ dg @ ph0.T
    # start clock (derivation 3)
    g = ph0 @ start_velocity(run)
    units["tau"] = np.outer(g, g)
    x = np.zeros((3 * k, 3))
    x[:, 0] = -g
    th = run.gt[idx, 2]
    for a in range(k):
        c, s = math.cos(th[a]), math.sin(th[a])
        x[3 * a : 3 * a + 2, 1:] = [[c - 1, -s], [s, c - 1]]
    sens = sensitivities(traj, ("left_scale", "right_scale", "wheel_base"))
    jsys = np.stack(
        [
            sens["left_scale"][idx],
            sens["right_scale"][idx],
            sens["wheel_base"][idx] * robot.wheel_base,
        ],
        axis=-1,
    ).reshape(3 * k, 3)
    ss, dof = standstill_scatter(run, idx)
    blk = RunBlock(
        run.name, set_id, run_kind(kind, run), idx, e.ravel(), units, jsys, x, odo[idx], ss, dof
    )
    add_constant_diag(blk, run, robot)
    return blk


def constant_diag_units(b: RunBlock) -> tuple[F, F]:
    """Constant diagonal growth model: variance ``q_p`` per metre (x, y), ``q_h`` per radian
    turned (heading), independent increments, so ``Cov(e_k, e_l) = D(min(k, l))``."""
    return b.units["cd_pos_src"], b.units["cd_head_src"]


def add_constant_diag(b: RunBlock, run: OptiOdomRun, robot: DiffDrive) -> None:
    """Attach the constant-diagonal unit matrices to a block (path length, angle turned)."""
    dl, dr = run.wheel_distances(robot)
    s = np.r_[0.0, np.cumsum(np.abs(0.5 * (dl + dr)))][b.idx]
    a = np.r_[0.0, np.cumsum(np.abs((dr - dl) / robot.wheel_base))][b.idx]
    k = b.idx.size
    mp, mh = np.minimum.outer(s, s), np.minimum.outer(a, a)
    b.units["cd_pos_src"] = np.kron(mp, np.diag([1.0, 1.0, 0.0]))
    b.units["cd_head_src"] = np.kron(mh, np.diag([0.0, 0.0, 1.0]))
    assert b.units["cd_pos_src"].shape == (3 * k, 3 * k)

"""The model's covariance of a held-out run's end pose (section 4).

Part of the prototype indexed by :mod:`model` (its docstring has the derivations).
"""

from __future__ import annotations

import math

import numpy as np
from honesty_clock import F
from honesty_sources import RandomParameters, error_model
from honesty_windows import lever_arm_correct, odometry, perturbed

from odokit.core.kelly import (
    Trajectory,
    propagate,
)
from odokit.core.robot import DiffDrive
from odokit.io.optiodom import OptiOdomRun


def end_parameter_jacobian(run: OptiOdomRun, robot: DiffDrive, h: float = 1e-6) -> F:
    """``d p_end / d delta`` (world frame), central differences, shape (3, 3)."""
    out = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        out[:, j] = (
            odometry(run, perturbed(robot, e))[-1] - odometry(run, perturbed(robot, -e))[-1]
        ) / (2 * h)
    return out


def predict_end_covariance(
    run: OptiOdomRun, robot: DiffDrive, sd: dict[str, float], beta_cov5: F
) -> F:
    """Covariance of the end-pose error of a run with the fitted model (no ground truth).

    ``P = P_input (Kelly eq. 9 of the input terms) + J (S_re + Cov delta_hat) J^T`` plus the
    lever-arm estimate's uncertainty ``L Cov(l_hat) L^T`` with ``L = -(R(th) - I)`` and the
    delta/lever cross-covariance; ``beta_cov5`` is the 5 x 5 block of ``Cov(beta_hat)``.
    """
    dl, dr = run.wheel_distances(robot)
    traj = Trajectory.from_wheels(dl, dr, robot.wheel_base, dt=np.diff(run.t))
    m = error_model(sd)
    p = propagate(traj, m, engine="numpy").cov if m.sources else np.zeros((3, 3))
    th = odometry(run, robot)[-1, 2]
    c, s = math.cos(th), math.sin(th)
    g = np.zeros((3, 5))
    g[:, :3] = end_parameter_jacobian(run, robot)
    g[:2, 3:] = -np.array([[c - 1, -s], [s, c - 1]])
    s_re = RandomParameters(sd.get("re_diameter", 0.0), sd.get("re_base", 0.0)).matrix()
    return p + g[:, :3] @ s_re @ g[:, :3].T + g @ beta_cov5 @ g.T


def end_error(run: OptiOdomRun, robot: DiffDrive, lever: F) -> F:
    """Ground truth (lever-arm corrected) minus odometry at the end, heading wrapped."""
    gt = lever_arm_correct(run.gt[-1:], lever)[0]
    e = gt - odometry(run, robot)[-1]
    e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
    return e


def nees(e: F, p: F, s_gt: F) -> float:
    return float(e @ np.linalg.solve(p + s_gt, e))

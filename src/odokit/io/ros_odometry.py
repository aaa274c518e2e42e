"""JointStates to odometry: wheel joint angles to poses and twists with their covariances.

:func:`joint_state_odometry` is what ``odokit ros-odometry`` computes between reading a bag
(:func:`odokit.io.rosbag.read_joint_states`) and writing one
(:func:`odokit.io.rosbag.write_odometry`): each wheel's distance between two messages is
its joint angle's change (rad) times the wheel's radius (half its diameter, m); the poses
and covariances are those of :func:`odokit.core.dead_reckoning.dead_reckon` (world frame,
heading accumulated); the twist ``[v, omega]`` over each interval between stamps and its
covariance :func:`odokit.core.online.twist` (body frame), none (NaN, zero covariance) at
the first message.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from odokit.core.checks import FloatArray
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.error_model import RobotNoise, robot_noise
from odokit.core.online import twist
from odokit.core.robot import DiffDrive
from odokit.io.rosbag import JointLog

__all__ = ["JointOdometry", "joint_state_odometry"]


class JointOdometry(NamedTuple):
    """At each JointState message: ``poses`` (N, 3), ``covs`` (N, 3, 3), ``twists`` (N, 2)
    m/s and rad/s (NaN at the first message), ``twist_covs`` (N, 2, 2)."""

    poses: FloatArray
    covs: FloatArray
    twists: FloatArray
    twist_covs: FloatArray


def joint_state_odometry(
    log: JointLog, robot: DiffDrive, noise: RobotNoise = None
) -> JointOdometry:
    """The odometry of wheel joint angles (module docstring); ``noise`` the robot's error
    model (WheelNoise, plus SlipNoise when it has one)."""
    dl = np.diff(log.left) * (robot.left_diameter / 2)
    dr = np.diff(log.right) * (robot.right_diameter / 2)
    r = dead_reckon(dl, dr, robot.wheel_base, noise=noise)
    dt = np.diff(log.stamp_ns) / 1e9
    twists = np.full((log.t.size, 2), np.nan)
    covs = np.zeros((log.t.size, 2, 2))
    wheels, slip = robot_noise(noise)
    twists[1:], covs[1:] = twist(dl, dr, dt, robot.wheel_base, *wheels.variances(dl, dr), slip=slip)
    return JointOdometry(r.poses, r.covs, twists, covs)

"""JointStates to odometry, a whole recording at once: what ``odokit ros-odometry`` computes
between reading a bag (:func:`odokit.io.rosbag.read_wheel_readings`) and writing one
(:func:`odokit.io.rosbag_write.write_odometry`).

It is the per-message step of the live node (:class:`odokit.io.joint_odometry.
JointStateOdometry`: each wheel's distance between two messages its joint angle's change
times the wheel's radius, or its velocity integrated over the stamps; the pose and its
covariance by the online estimator, world frame, heading accumulated; the twist
``[v, omega]`` over each interval and its covariance, body frame) run over every reading in
stamp order, so that a bag replayed into ``odokit node`` gives the very messages this
writes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from odokit.core.checks import FloatArray
from odokit.core.error_model import RobotNoise
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import SystematicUncertainty
from odokit.errors import DataFormatError
from odokit.io.joint_odometry import JointStateOdometry
from odokit.io.rosbag import WheelReadings

__all__ = ["JointOdometry", "joint_state_odometry"]


class JointOdometry(NamedTuple):
    """At each JointState message used: ``stamp_ns`` (N,) int64, ``poses`` (N, 3),
    ``covs`` (N, 3, 3), ``twists`` (N, 2) m/s and rad/s, ``twist_covs`` (N, 2, 2); ``source``
    (:attr:`odokit.io.joint_odometry.JointStateOdometry.source`)."""

    stamp_ns: NDArray[np.int64]
    poses: FloatArray
    covs: FloatArray
    twists: FloatArray
    twist_covs: FloatArray
    source: str  # what the distances came from: "position", "velocity" or both


def joint_state_odometry(
    log: WheelReadings,
    robot: DiffDrive,
    noise: RobotNoise,
    left_joint: str,
    right_joint: str,
    source: str = "the bag",
    systematic: SystematicUncertainty | None = None,
) -> JointOdometry:
    """The odometry of a recording's wheel readings (module docstring); ``noise`` the
    robot's error model (WheelNoise, plus SlipNoise when it has one); ``source`` names the
    bag in messages; ``systematic`` the robot file's ``[systematic]`` (the calibrated
    parameters' own uncertainty, in every pose covariance).

    Raises :class:`~odokit.errors.DataFormatError` when fewer than two messages hold the
    wheel joints, or a message shares neither positions nor velocities of the wheel joints
    with the one before it."""
    if len(log.readings) < 2:
        raise DataFormatError(
            f"{source}: fewer than 2 JointState messages with the wheel joints on {log.topic}"
        )
    stream = JointStateOdometry(robot, noise, left_joint, right_joint, systematic=systematic)
    steps = [s for s in map(stream.update_reading, log.readings) if s is not None]
    if stream.counts.rejected:  # positions in one message, only velocities in the next
        raise DataFormatError(
            f"{source}: {stream.counts.rejected} JointState messages share neither "
            "positions nor velocities of the wheel joints with the previous one"
        )
    return JointOdometry(
        np.array([s.stamp_ns for s in steps], dtype=np.int64),
        np.array([s.pose for s in steps]),
        np.array([s.cov for s in steps]),
        np.array([s.twist for s in steps]),
        np.array([s.twist_cov for s in steps]),
        stream.source,
    )

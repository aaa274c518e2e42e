"""``odokit node``: the live ROS 2 node (:mod:`odokit.io.ros2_node`)."""

from __future__ import annotations

import argparse

from odokit.cli._options import Parents, Subparsers, add_command

NAME = "node"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="run the ROS 2 node: JointState in, Odometry (propagated covariance) and /tf out",
        description="Run an rclpy node that subscribes to sensor_msgs/JointState (and "
        "optionally sensor_msgs/Imu) and publishes nav_msgs/Odometry with the propagated "
        "pose covariance and the twist covariance, and odom -> base_link on /tf, exactly "
        "as `odokit ros-odometry` writes them for a bag. ROS parameters after --ros-args "
        "(-p name:=value): robot, left_joint, right_joint, topic, imu_topic, odom_topic, "
        "tf_topic, no_tf, frame_id, child_frame_id, unobserved_variance, qos_depth, "
        "qos_reliability, reset_topic, report_period. DDS stays on this machine (loopback "
        "and shared memory) unless --network. Needs ROS 2's rclpy: pip install "
        "'odokit[ros2]' or a ROS 2 install.",
        epilog="example:\n  odokit node --robot robot.toml --ros-args -p "
        "left_joint:=wheel_left_joint -p right_joint:=wheel_right_joint",
        parents=[],
    )
    p.add_argument("--robot", metavar="FILE", help="robot TOML with [noise] (or -p robot:=FILE)")
    p.add_argument(
        "--network",
        action="store_true",
        help="use the ROS 2 environment's DDS settings as they are (reach other machines); "
        "by default DDS uses loopback and shared memory only",
    )
    p.add_argument(
        "ros_args",
        nargs=argparse.REMAINDER,
        metavar="--ros-args ...",
        help="ROS arguments: parameters (-p name:=value), remapping (-r from:=to)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from odokit.cli._options import CliError
    from odokit.io import ros2_node

    ros_args = list(args.ros_args)
    if ros_args and ros_args[0] != "--ros-args":
        raise CliError(f"odokit {NAME}: unexpected argument {ros_args[0]!r} (before --ros-args?)")
    ros2_node.prepare_env(args.network)
    try:
        import rclpy  # noqa: F401
    except ImportError as exc:
        raise CliError(
            f"odokit {NAME}: ROS 2's rclpy is not importable ({exc}): pip install "
            "'odokit[ros2]' or source a ROS 2 install"
        ) from None
    return ros2_node.run(args.robot, ros_args)

"""``odokit ros-odometry``: JointState bag in, nav_msgs/Odometry bag with covariance out."""

from __future__ import annotations

import argparse

from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    output_options,
    refuse_overwrite,
)

NAME = "ros-odometry"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    out = output_options(required=False, help="output bag (.bag: ROS 1, else a ROS 2 folder)")
    p = add_command(
        subparsers,
        NAME,
        help="JointState bag in, nav_msgs/Odometry bag with propagated covariance out",
        description="Read the wheel joints of sensor_msgs/JointState messages from a ROS 1 "
        "or ROS 2 bag, dead-reckon them with covariance, write nav_msgs/Odometry (pose "
        "covariance x, y, yaw from odokit; z, roll, pitch unobserved). OUT ending in .bag "
        "is ROS 1, otherwise a ROS 2 bag folder. Needs the extra: pip install 'odokit[ros]'.",
        epilog="example:\n  odokit ros-odometry in.bag -o out.bag --robot robot.toml "
        "--left-joint wheel_left_joint --right-joint wheel_right_joint",
        parents=[parents.robot_file, out],
    )
    p.add_argument("input", help="JointState bag")
    # odokit 0.1 took the output as a second positional argument: kept until 0.3, hidden
    p.add_argument("old_output", nargs="?", default=None, help=argparse.SUPPRESS)
    p.add_argument("--left-joint", default="left_wheel_joint")
    p.add_argument("--right-joint", default="right_wheel_joint")
    p.add_argument("--topic", default=None, help="JointState topic (default: any)")
    p.add_argument("--odom-topic", default="/odom")
    return p


def _output(args: argparse.Namespace) -> str:
    if args.output is not None and args.old_output is not None:
        raise CliError(f"odokit {NAME}: give the output once, as -o/--output OUT")
    output: str | None = args.output or args.old_output
    if output is None:
        raise CliError(f"odokit {NAME}: the following arguments are required: -o/--output")
    return output


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from odokit.core.dead_reckoning import dead_reckon
    from odokit.core.online import twist
    from odokit.io.robot_file import read_robot
    from odokit.io.rosbag import read_joint_states, write_odometry

    rf = read_robot(args.robot)
    robot, noise = rf.robot, rf.noise
    out = refuse_overwrite(_output(args), args.force)
    log = read_joint_states(args.input, args.left_joint, args.right_joint, args.topic)
    dl = np.diff(log.left) * robot.left_diameter / 2
    dr = np.diff(log.right) * robot.right_diameter / 2
    r = dead_reckon(dl, dr, robot.wheel_base, noise.k_left, noise.k_right)
    dt = np.diff(log.t)
    if np.any(dt <= 0):
        raise CliError(f"{args.input}: JointState stamps must increase strictly")
    twists = np.full((log.t.size, 2), np.nan)
    tc = np.zeros((log.t.size, 2, 2))
    twists[1:], tc[1:] = twist(dl, dr, dt, robot.wheel_base, *noise.variances(dl, dr))
    write_odometry(
        out,
        log.t,
        r.poses,
        r.covs,
        topic=args.odom_topic,
        force=args.force,
        twists=twists,
        twist_covs=tc,
    )
    print(f"wrote {log.t.shape[0]} nav_msgs/Odometry messages to {out}")
    return 0

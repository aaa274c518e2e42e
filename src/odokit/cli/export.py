"""``odokit export ros2-control``: a calibrated robot file to diff_drive_controller YAML."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from odokit.cli._options import CliError, Parents, Subparsers, add_command, finite

if TYPE_CHECKING:
    from odokit.io.drive_file import DriveFile

NAME = "export"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="a calibrated robot to other software's configuration (ros2-control)",
        description="Write ros2_control's diff_drive_controller parameters (ROS 2 YAML) of "
        "a calibrated robot file: wheel_separation, wheel_radius and the three "
        "multipliers (reproducing the calibrated odometry), publish_rate, and the pose and "
        "twist covariance diagonals of the robot's wheel noise at --speed V driving "
        "straight and --rate HZ (a constant covariance is a compromise; the file says "
        "what odokit publishes instead).",
        epilog="example:\n  odokit export ros2-control --robot robot.toml -o diff_drive.yaml "
        "--speed 0.5 --rate 50",
        # the wheel noise is what it exports: no --no-noise (a file without [noise] refused)
        parents=[parents.robot_only, parents.output, parents.json],
    )
    p.add_argument(
        "target",
        choices=["ros2-control", "nav2-amcl", "robot-localization"],
        help="what to export to: ros2_control's diff_drive_controller, nav2 amcl's "
        "odometry noise (alpha1-alpha5, fitted; the fit quality is printed), or "
        "robot_localization ekf_node's odometry source",
    )
    p.add_argument("--odom-topic", default="/odom", help="robot-localization: odokit's topic")
    p.add_argument(
        "--imu-topic", default="/imu", help="robot-localization: IMU topic ('' for none)"
    )
    p.add_argument("--node-name", help="the node's name (default amcl, ekf_filter_node)")
    p.add_argument(
        "--speed", type=finite, default=0.5, metavar="V", help="speed, m/s (default 0.5)"
    )
    p.add_argument("--rate", type=finite, default=50.0, metavar="HZ", help="update rate, Hz")
    p.add_argument("--nominal", metavar="FILE", help="nominal robot TOML: multipliers vs it")
    for side in ("left", "right"):
        p.add_argument(
            f"--{side}-joint",
            default=None,
            help=f"{side} wheel joint name (default {side}_wheel_joint)",
        )
    p.add_argument(
        "--controller-name",
        default=None,
        help="the controller's name (default diff_drive_controller, or the drive's controller)",
    )
    p.add_argument(
        "--unobserved-variance",
        type=finite,
        default=1e6,
        metavar="V",
        help="variance of the unobserved pose and twist entries, m^2 or rad^2 "
        "((m/s)^2, (rad/s)^2 for the twist; default 1e6)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    if args.target != "ros2-control":
        from odokit.cli._export_nav import run_nav

        return run_nav(args)
    from dataclasses import asdict

    from odokit.core.plausibility import DEFAULT_LIMITS
    from odokit.io.drive_file import read_drive_robot
    from odokit.io.robot_file import read_robot
    from odokit.io.ros2_control import (
        check_joint_name,
        check_node_name,
        diff_drive_parameters,
        to_yaml,
        write_diff_drive_yaml,
    )

    df = read_drive_robot(args.robot)
    limits = df.differential.limits if df.differential is not None else DEFAULT_LIMITS
    if not 0 < args.speed <= limits.wheel_speed:  # 500 m/s wrote believable covariances
        raise CliError(
            f"--speed must be in (0, {limits.wheel_speed:g}] m/s (the robot file's [limits] "
            f"wheel_speed, else the bound for wheeled robots), got {args.speed:g}"
        )
    if df.differential is None:  # another drive: its exporter (odokit.io.drive_exports)
        return _export_drive(args, df)
    if args.controller_name is None:
        args.controller_name = "diff_drive_controller"
    args.left_joint = "left_wheel_joint" if args.left_joint is None else args.left_joint
    args.right_joint = "right_wheel_joint" if args.right_joint is None else args.right_joint
    check_node_name(args.controller_name, "--controller-name")
    check_joint_name(args.left_joint, "--left-joint")
    check_joint_name(args.right_joint, "--right-joint")
    rf = read_robot(args.robot)
    nominal = None if args.nominal is None else read_robot(args.nominal).robot
    params = diff_drive_parameters(
        rf.robot,
        rf.noise,
        speed=args.speed,
        rate=args.rate,
        nominal=nominal,
        left_joint=args.left_joint,
        right_joint=args.right_joint,
        unobserved_variance=args.unobserved_variance,
    )
    text = to_yaml(params, controller=args.controller_name, source=str(args.robot))
    inputs = (args.robot, args.nominal)
    out = write_diff_drive_yaml(args.output, text, force=args.force, inputs=inputs)
    if args.json:
        print(json.dumps({"output": str(out), **asdict(params)}))
    else:
        print(f"wrote {args.controller_name} parameters to {out}")
    return 0


def _export_drive(args: argparse.Namespace, df: DriveFile) -> int:
    from odokit.io.drive_exports import ros2_control_yaml, write_drive_yaml

    flags = {"--nominal": args.nominal, "--left-joint": args.left_joint}
    flags["--right-joint"] = args.right_joint
    given = [f for f, v in flags.items() if v is not None]
    if given:
        raise CliError(f"{given[0]} applies to a differential drive, not a {df.kind} drive")
    text = ros2_control_yaml(
        df.drive,
        df.noise,
        controller=args.controller_name,
        speed=args.speed,
        rate=args.rate,
        unobserved_variance=args.unobserved_variance,
        source=str(args.robot),
    )
    out = write_drive_yaml(args.output, text, force=args.force, inputs=(args.robot,))
    if args.json:
        print(json.dumps({"output": str(out), "drive": df.kind}))
    else:
        print(f"wrote the {df.kind} drive's ros2_control parameters to {out}")
    return 0

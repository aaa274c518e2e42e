"""``odokit systematic``: pose error caused by parameter errors, and its sensitivities."""

from __future__ import annotations

import argparse

from odokit.cli._motion import kelly_trajectory
from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    finite,
    require_wheel_base,
)

NAME = "systematic"

# what d(pose)/d(parameter) is per: a fraction, m, rad/s
PER = {
    "left_scale": "1 (a fraction)",
    "right_scale": "1 (a fraction)",
    "wheel_base": "m",
    "gyro_bias": "rad/s",
}


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="pose error caused by parameter errors, and its sensitivities",
        description="First-order pose error (true minus odometry) at the end of the moves "
        "caused by systematic parameter errors, by Kelly's transition matrix, and "
        "d(pose)/d(parameter). Scale errors are fractions (the wheel truly travels (1 + e) "
        "times the computed distance), the wheel-base error is in m (true minus nominal), "
        "the gyro bias in rad/s (reading minus true rate; needs --speed).",
        epilog="example:\n  odokit systematic --wheel-base 0.4 --move 2,2 --move -0.31,0.31 "
        "--left-scale-error 0.002 --wheel-base-error 0.001 --json",
        parents=[parents.robot, parents.path, parents.json],
    )
    p.add_argument(
        "--left-scale-error",
        type=finite,
        default=0.0,
        metavar="E",
        help="left wheel scale error, a fraction (dimensionless; 0.002 = 0.2 %%)",
    )
    p.add_argument(
        "--right-scale-error",
        type=finite,
        default=0.0,
        metavar="E",
        help="right wheel scale error, a fraction (dimensionless)",
    )
    p.add_argument(
        "--wheel-base-error",
        type=finite,
        default=0.0,
        metavar="M",
        help="wheel-base error (true minus nominal), m",
    )
    p.add_argument(
        "--gyro-bias",
        type=finite,
        default=0.0,
        metavar="RAD_S",
        help="gyro bias (reading minus true rate), rad/s; needs --speed",
    )
    p.add_argument("--speed", type=finite, default=None, metavar="V", help="constant speed, m/s")
    return p


def run(args: argparse.Namespace) -> int:
    import json

    from odokit.core.systematic import PARAMETERS, SystematicErrors, pose_error, sensitivities

    require_wheel_base(args, NAME)
    if args.gyro_bias and args.speed is None:
        raise CliError("--gyro-bias needs --speed V (m/s) to turn path length into time")
    traj = kelly_trajectory(args)
    errors = SystematicErrors(
        args.left_scale_error, args.right_scale_error, args.wheel_base_error, args.gyro_bias
    )
    names = PARAMETERS if args.speed is not None else PARAMETERS[:3]
    sens = {k: v[-1].tolist() for k, v in sensitivities(traj, names).items()}
    err = pose_error(traj, errors)[-1]
    if args.json:
        print(json.dumps({"pose_error": err.tolist(), "sensitivity": sens}))
        return 0
    print(
        f"pose error (true - odometry): dx {err[0]:.6g} m, dy {err[1]:.6g} m, "
        f"dtheta {err[2]:.6g} rad"
    )
    for k, v in sens.items():
        print(
            f"d pose / d {k:<12} [{v[0]: .6g} m, {v[1]: .6g} m, {v[2]: .6g} rad] "
            f"per {PER.get(k, '1')}"
        )
    return 0

"""``odokit requirement``: how good must the sensors be for a required final accuracy."""

from __future__ import annotations

import argparse

from odokit.cli._motion import cov0_matrix, kelly_model, kelly_trajectory
from odokit.cli._options import (
    Parents,
    Subparsers,
    add_command,
    finite,
    kelly_options,
    require_wheel_base,
)

NAME = "requirement"

# the units of the error sources' parameters, as printed
UNITS = {
    "k_left": "m^1/2",
    "k_right": "m^1/2",
    "encoder_alpha": "m",
    "gyro_density": "rad^2/s",
    "correlation": "(dimensionless)",
    "res_left": "m",
    "res_right": "m",
    "along": "m^1/2",
    "turn_along": "m/rad^1/2",
    "turn_heading": "rad^1/2",
}


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="how good must the sensors be for a required final accuracy",
        description="Scale the noise budget (the predict flags, and a --robot file's "
        "SlipNoise terms) so the final error meets one bound exactly: prints the variance "
        "scale and the resulting parameters.",
        epilog="example:\n  odokit requirement --wheel-base 0.4 --k-left 0.003 --k-right 0.002 "
        "--move 3,1 --max-ellipse-95 0.005 --json",
        parents=[
            parents.robot,
            parents.noise,
            parents.motion,
            kelly_options(heading=False),
            parents.json,
        ],
    )
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--max-std-x", type=finite, metavar="M", help="bound on the std of x, m")
    g.add_argument("--max-std-y", type=finite, metavar="M", help="bound on the std of y, m")
    g.add_argument(
        "--max-std-theta", type=finite, metavar="RAD", help="bound on the std of theta, rad"
    )
    g.add_argument(
        "--max-ellipse-95",
        type=finite,
        metavar="M",
        help="bound on the semi-major axis of the 95%% position ellipse, m",
    )
    return p


def run(args: argparse.Namespace) -> int:
    import json
    import math

    from odokit.core.sizing import ellipse_95_semi_major, required_scale
    from odokit.core.stats import standard_deviations

    require_wheel_base(args, NAME)
    model = kelly_model(args)
    slip = getattr(args, "slip", None)  # the robot file's SlipNoise, scaled with the rest
    r = required_scale(
        kelly_trajectory(args),
        model + slip if slip else model,
        cov0=cov0_matrix(args),
        max_std_x=args.max_std_x,
        max_std_y=args.max_std_y,
        max_std_theta=args.max_std_theta,
        max_ellipse_95=args.max_ellipse_95,
    )
    params = r.parameters()
    if args.json:
        print(json.dumps({"variance_scale": r.variance_scale, "parameters": params}))
        return 0
    std = standard_deviations(r.cov)
    print(
        f"variance scale: {r.variance_scale:.6g} (standard deviations x "
        f"{math.sqrt(r.variance_scale):.6g})"
    )
    for k, v in params.items():
        print(f"  {k} = {v:.6g} {UNITS.get(k, '')}".rstrip())
    print(
        f"final std x {std[0]:.6g} m, y {std[1]:.6g} m, theta {std[2]:.6g} rad; "
        f"95% ellipse semi-major {ellipse_95_semi_major(r.cov):.6g} m"
    )
    return 0

"""``odokit predict``: pose and covariance after a sequence of wheel moves."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from odokit.cli._inputs import refuse_slip
from odokit.cli._motion import (
    cov0_matrix,
    kelly_model,
    kelly_trajectory,
    print_prediction,
    wheel_moves,
)
from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    kelly_options,
    require_wheel_base,
)

if TYPE_CHECKING:
    from odokit.core.dead_reckoning import DeadReckoning

NAME = "predict"

EPILOG = """\
example (Chong & Kleeman Table 1, column II):
  odokit predict --wheel-base 0.4 --k-left 0.003 --k-right 0.002 --move 3,1
  odokit predict --wheel-base 0.4 --move 1,1 --move -0.2,0.2 --cov0-diag 1e-4,1e-4,1e-3 --json
"""


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="pose and covariance after a sequence of wheel moves",
        description="Pose and first-order covariance after a sequence of constant-curvature "
        "moves (Chong & Kleeman 1997 eqs. 21-28, or the classical model of eqs. 1-3).",
        epilog=EPILOG,
        parents=[parents.robot, parents.noise, parents.motion, kelly_options(), parents.json],
    )
    p.add_argument(
        "--model",
        choices=["first-order", "classical", "kelly", "exact"],
        default="first-order",
        help="first-order: Chong & Kleeman's wheel-noise model (default); classical: "
        "rotation then translation with uncorrelated errors; kelly: Kelly's general "
        "solution with the sources below; exact: the wheel-noise model's exact mean and "
        "covariance (no linearization). A --robot file's SlipNoise terms (along, "
        "turn_along, turn_heading) are carried by first-order and kelly and refused by "
        "classical and exact",
    )
    return p


def run(args: argparse.Namespace) -> int:
    from odokit.core.classical import classical_predict
    from odokit.core.dead_reckoning import dead_reckon

    require_wheel_base(args, NAME)
    kelly_flags = (
        [f for f in ("encoder_alpha", "gyro_density", "compass_density") if getattr(args, f)]
        + (["heading"] if args.heading else [])
        + (["speed"] if args.speed is not None else [])
    )
    if args.model != "kelly" and kelly_flags:
        names = ", ".join("--" + f.replace("_", "-") for f in kelly_flags)
        raise CliError(f"{names}: needs --model kelly")
    if args.model == "kelly":
        r = _kelly_predict(args)
        print_prediction(args, r.pose, r.cov)
        return 0
    wheel_args = (*wheel_moves(args), args.wheel_base, args.k_left, args.k_right)
    if args.model == "first-order":  # the wheel noise of the flags, the file's SlipNoise
        slip = getattr(args, "slip", None)
        r = dead_reckon(*wheel_args, pose0=args.pose0, cov0=cov0_matrix(args), noise=slip)
        print_prediction(args, r.pose, r.cov)
        return 0
    refuse_slip(args, f"--model {args.model}", "--model first-order or kelly")
    if args.model == "exact":
        from odokit.core.exact import exact_moments

        ex = exact_moments(*wheel_args, pose0=args.pose0, cov0=cov0_matrix(args))
        print_prediction(args, ex.pose, ex.cov)
        return 0
    r = classical_predict(*wheel_args, pose0=args.pose0, cov0=cov0_matrix(args))
    print_prediction(args, r.pose, r.cov)
    return 0


def _kelly_predict(args: argparse.Namespace) -> DeadReckoning:
    from odokit.core.kelly.propagation import propagate, propagate_direct

    traj = kelly_trajectory(args)
    if (args.heading or "integrated") == "direct":
        refuse_slip(args, "--heading direct", "--heading integrated")
        if args.gyro_density:
            raise CliError("--gyro-density applies to --heading integrated, not direct")
        return propagate_direct(
            traj,
            args.encoder_alpha,
            args.compass_density,
            cov0_matrix(args),
            k_left=args.k_left,
            k_right=args.k_right,
        )
    if args.compass_density:
        raise CliError("--compass-density applies to --heading direct")
    model = kelly_model(args)
    slip = getattr(args, "slip", None)
    return propagate(traj, model + slip if slip else model, cov0_matrix(args))

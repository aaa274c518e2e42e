"""``odokit simulate``: Monte Carlo of the wheel-noise model along a sequence of moves."""

from __future__ import annotations

import argparse

from odokit.cli._inputs import Progress
from odokit.cli._motion import cov0_matrix, summary, wheel_moves
from odokit.cli._options import (
    Parents,
    Subparsers,
    add_command,
    count,
    require_wheel_base,
    runs,
    seed,
    show_progress,
)

NAME = "simulate"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="Monte Carlo of the wheel-noise model along a sequence of moves",
        description="Monte Carlo of Chong & Kleeman's wheel-noise model: each move split into "
        "partitions, each partition's wheel distances perturbed (variance k^2 |d|) and "
        "integrated as an exact arc; a --robot file's SlipNoise terms (along, turn_along, "
        "turn_heading) add distance and heading errors per partition. Identical for a "
        "given seed whatever --workers.",
        epilog="example (Chong & Kleeman Table 1, column II, at the paper's size):\n"
        "  odokit simulate --wheel-base 0.4 --k-left 0.003 --k-right 0.002 --move 3,1 \\\n"
        "                  --runs 10000 --partitions 10000 --seed 1 --json",
        parents=[parents.robot, parents.noise, parents.motion, parents.json, parents.progress],
    )
    p.add_argument(
        "--runs",
        type=runs,
        required=True,
        metavar="M",
        help="simulated runs, >= 2 (a covariance needs two)",
    )
    p.add_argument("--partitions", type=count, required=True, metavar="N", help="parts per move")
    p.add_argument("--seed", type=seed, required=True, metavar="S", help="integer seed >= 0")
    p.add_argument("--workers", type=count, default=None, metavar="W", help="processes")
    return p


def run(args: argparse.Namespace) -> int:
    import json

    from odokit.core.checks import finite_result, overflow_guard  # numpy: not at import
    from odokit.core.montecarlo import simulate

    require_wheel_base(args, NAME)
    left, right = wheel_moves(args)
    bar = Progress(show_progress(args), args.runs, unit="run", desc=NAME)
    with overflow_guard(), bar:  # checked below
        r = simulate(
            left,
            right,
            args.wheel_base,
            args.k_left,
            args.k_right,
            pose0=args.pose0,
            cov0=cov0_matrix(args),
            noise=getattr(args, "slip", None),  # the robot file's SlipNoise, if any
            runs=args.runs,
            partitions=args.partitions,
            seed=args.seed,
            workers=args.workers,
            progress=bar.advance_to(),
        )
    # sums of 1e300-sized end points overflow: one clear error, never NaN in the output
    finite_result(r.pose, "mean", "`--move`, `--wheel-base` and `--pose0`")
    finite_result(r.cov, "covariance", "`--move`, `--wheel-base`, `--k-left` and `--k-right`")
    if args.json:
        keys = {"runs": r.runs, "partitions": r.partitions, "seed": r.seed}
        print(json.dumps({"mean": r.pose.tolist(), "cov": r.cov.tolist(), **keys}))
        return 0
    model = (
        f"Monte Carlo ({r.runs} runs x {r.partitions} partitions, seed {r.seed}, engine {r.engine})"
    )
    print(summary(r.pose, r.cov, model))
    return 0

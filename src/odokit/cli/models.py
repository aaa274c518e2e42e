"""Commands on the error models.

predict, simulate, reproduce, tables, systematic, requirement.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from odokit.cli._shared import (
    CliError,
    _cov0,
    _kelly_model,
    _print_prediction,
    _summary,
    _trajectory,
)


def _cmd_predict(args: argparse.Namespace) -> int:
    from odokit.core.classical import classical_predict
    from odokit.core.dead_reckoning import dead_reckon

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
        _print_prediction(args, r.pose, r.cov)
        return 0
    moves = np.array(args.move)
    wheel_args = (moves[:, 0], moves[:, 1], args.wheel_base, args.k_left, args.k_right)
    if args.model == "exact":
        from odokit.core.exact import exact_moments

        ex = exact_moments(*wheel_args, pose0=args.pose0, cov0=_cov0(args))
        _print_prediction(args, ex.mean, ex.cov)
        return 0
    fn = dead_reckon if args.model == "first-order" else classical_predict
    r = fn(*wheel_args, pose0=args.pose0, cov0=_cov0(args))
    _print_prediction(args, r.pose, r.cov)
    return 0


def _kelly_predict(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from odokit.core.kelly import propagate, propagate_direct

    traj = _trajectory(args)
    if (args.heading or "integrated") == "direct":
        if args.gyro_density:
            raise CliError("--gyro-density applies to --heading integrated, not direct")
        return propagate_direct(
            traj,  # type: ignore[arg-type]
            args.encoder_alpha,
            args.compass_density,
            _cov0(args),
            k_left=args.k_left,
            k_right=args.k_right,
        )
    if args.compass_density:
        raise CliError("--compass-density applies to --heading direct")
    return propagate(traj, _kelly_model(args), _cov0(args))  # type: ignore[arg-type]


def _cmd_systematic(args: argparse.Namespace) -> int:
    from odokit.core.kelly import Trajectory
    from odokit.core.systematic import PARAMETERS, SystematicErrors, pose_error, sensitivities

    moves = np.array(args.move)
    if args.gyro_bias and args.speed is None:
        raise CliError("--gyro-bias needs --speed V (m/s) to turn path length into time")
    traj = Trajectory.from_wheels(
        moves[:, 0], moves[:, 1], args.wheel_base, args.pose0, speed=args.speed
    )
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
        print(f"d pose / d {k:<12} [{v[0]: .6g}, {v[1]: .6g}, {v[2]: .6g}]")
    return 0


def _cmd_requirement(args: argparse.Namespace) -> int:
    from odokit.core.sizing import ellipse_95_semi_major, required_scale

    traj = _trajectory(args)
    r = required_scale(
        traj,  # type: ignore[arg-type]
        _kelly_model(args),  # type: ignore[arg-type]
        cov0=_cov0(args),
        max_std_x=args.max_std_x,
        max_std_y=args.max_std_y,
        max_std_theta=args.max_std_theta,
        max_ellipse_95=args.max_ellipse_95,
    )
    params = r.parameters()
    if args.json:
        print(json.dumps({"variance_scale": r.variance_scale, "parameters": params}))
        return 0
    std = np.sqrt(np.diag(r.cov))
    print(
        f"variance scale: {r.variance_scale:.6g} (standard deviations x "
        f"{math.sqrt(r.variance_scale):.6g})"
    )
    for k, v in params.items():
        print(f"  {k} = {v:.6g}")
    print(
        f"final std x {std[0]:.6g} m, y {std[1]:.6g} m, theta {std[2]:.6g} rad; "
        f"95% ellipse semi-major {ellipse_95_semi_major(r.cov):.6g} m"
    )
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from odokit.core.montecarlo import simulate

    moves = np.array(args.move)
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    r = simulate(
        moves[:, 0],
        moves[:, 1],
        args.wheel_base,
        args.k_left,
        args.k_right,
        pose0=args.pose0,
        cov0=_cov0(args),
        runs=args.runs,
        partitions=args.partitions,
        seed=args.seed,
        workers=args.workers,
        progress=progress,
    )
    if args.json:
        print(
            json.dumps(
                {
                    "mean": r.mean.tolist(),
                    "cov": r.cov.tolist(),
                    "runs": r.runs,
                    "partitions": r.partitions,
                    "seed": r.seed,
                }
            )
        )
        return 0
    print(
        _summary(
            r.mean,
            r.cov,
            f"Monte Carlo ({r.runs} runs x {r.partitions} partitions, "
            f"seed {r.seed}, engine {r.engine})",
        )
    )
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:

    from odokit.studies.reproduce import reproduce_chong_kleeman, to_csv, to_markdown

    runs = args.runs or (1000 if args.quick else 10_000)
    partitions = args.partitions or (1000 if args.quick else 10_000)
    out = Path(args.out)
    md_path, csv_path = out / "chong_kleeman_1997.md", out / "chong_kleeman_1997.csv"
    for p in (md_path, csv_path):
        if p.exists() and not args.force:
            raise CliError(f"{p} exists; pass --force to overwrite it")
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out} exists and is not a folder")
    from tqdm import tqdm

    # one step per setting (7 tables x 3 columns), shown on a terminal only
    bar = tqdm(
        total=21, unit="setting", desc="reproduce", disable=not sys.stderr.isatty(), leave=False
    )

    def note(msg: str) -> None:
        bar.set_postfix_str(msg)
        bar.update(1)

    try:
        rows, summary = reproduce_chong_kleeman(
            runs=runs,
            partitions=partitions,
            seed=args.seed,
            workers=args.workers,
            progress=note,
        )
    finally:
        bar.close()
    out.mkdir(parents=True, exist_ok=True)
    md_path.write_text(to_markdown(rows, summary))
    csv_path.write_text(to_csv(rows))
    print(f"wrote {md_path} and {csv_path} ({summary['seconds']} s)")
    return 0


def _cmd_tables(args: argparse.Namespace) -> int:
    from odokit.studies.paper_tables import load_tables, theory_value

    cells = load_tables()
    print("Chong & Kleeman 1997, Tables 1-7, 'Theory' columns: printed vs odokit")
    print("(B = 0.4 m; difference in units of the last printed digit)\n")
    print(f"{'table':>5} {'col':>4} {'quantity':<12} {'printed':>12} {'odokit':>14} {'diff':>6}")
    worst = 0.0
    for c in cells:
        v = theory_value(c)
        diff = abs(v - c.printed) / c.last_digit
        flag = "" if c.status == "ok" else f"  [{c.status}]"
        if c.status == "ok":
            worst = max(worst, diff)
        print(
            f"{c.table:>5} {c.column:>4} {c.quantity:<12} {c.printed_text:>12} "
            f"{v:>14.7g} {diff:>6.2f}{flag}"
        )
    n_ok = sum(c.status == "ok" for c in cells)
    print(
        f"\n{n_ok} cells read cleanly agree to {worst:.2f} of a unit in the last printed digit;"
        f" {len(cells) - n_ok} cells are misprinted or imprecise in the paper (see the notes in"
        " odokit/data/chong_kleeman_1997_tables.csv)."
    )
    return 0

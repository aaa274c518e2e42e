"""``odokit calibrate``: systematic (umbmark, trajectory) or random (noise) odometry errors."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    apply_robot_file,
    count,
    finite,
    num,
)

if TYPE_CHECKING:
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import OptiOdomRun as Run

NAME = "calibrate"

EPILOG = """\
examples, on the real robot shipped with odokit (--bundled square: its OptiOdom squares):
  odokit calibrate umbmark --bundled square --json
  odokit calibrate trajectory --bundled square --write-robot robot.toml
  odokit calibrate noise --bundled square --robot robot.toml --write-robot robot-noise.toml
your own runs: --optiodom DIR [DIR ...] (OptiOdom set folders), or --csv FILE [FILE ...]
  (plain CSV runs: a header with t,x,y,theta,ticks_left,ticks_right, ticks as increments,
  ground truth relative to the start; the geometry from --robot FILE or --wheel-base,
  --left-diameter, --right-diameter and --ticks-per-rev)"""

GEOMETRY = ("wheel_base", "left_diameter", "right_diameter", "ticks_per_rev")


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="calibrate systematic (umbmark, trajectory) or random (noise) odometry errors",
        description="Calibrate from runs with ground truth: UMBmark from square runs in both "
        "senses; trajectory calibration (weighted least squares over windows of whole "
        "runs) of both wheel diameters and the wheel base; or a maximum-likelihood fit of "
        "k_left, k_right to repeated runs (each folder and sense one group; give the "
        "calibrated parameters). Nominal parameters default to the OptiOdom metadata.",
        epilog=EPILOG,
        parents=[parents.robot, parents.force, parents.json],
    )
    p.add_argument("method", choices=["umbmark", "trajectory", "noise"])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--optiodom", nargs="+", metavar="DIR", help="OptiOdom set folders")
    src.add_argument(
        "--csv",
        nargs="+",
        metavar="FILE",
        help="plain CSV runs (see below); for noise, repeats of one path (a group per sense)",
    )
    src.add_argument(
        "--bundled",
        choices=["square", "circular", "ivanjko"],
        default=None,
        help="the OptiOdom sets of that kind shipped with odokit (a real robot's runs)",
    )
    p.add_argument("--left-diameter", type=finite, default=None, metavar="D")
    p.add_argument("--right-diameter", type=finite, default=None, metavar="D")
    p.add_argument("--ticks-per-rev", type=finite, default=None, metavar="T")
    p.add_argument(
        "--side",
        type=finite,
        default=None,
        metavar="S",
        help="UMBmark square side, m (default: metadata, else from the runs)",
    )
    p.add_argument(
        "--window",
        type=count,
        default=40,
        metavar="N",
        help="trajectory: samples per window (default 40)",
    )
    p.add_argument(
        "--write-robot",
        metavar="FILE",
        default=None,
        help="write the calibrated robot description (TOML; --force overwrites it)",
    )
    return p


def run(args: argparse.Namespace) -> int:
    import json

    from odokit.io.outputs import check_output

    if args.bundled:
        from odokit.io.optiodom import bundled_set_dirs

        args.optiodom = [str(d) for d in bundled_set_dirs(args.bundled)]
    apply_robot_file(args)
    if args.write_robot:  # before the work: a refused output fails at once
        inputs = (args.robot, *(args.csv or ()), *(args.optiodom or ()))
        check_output(
            args.write_robot, kind="robot", force=args.force, inputs=inputs, name="--write-robot"
        )
    groups, robot, side = _load(args)
    res = _fit(args, groups, robot, side)
    if args.write_robot:
        _write_robot(args, robot, res)
    if args.json:
        print(json.dumps(res))
    else:
        for k, v in res.items():
            print(f"{k}: {v}")
    return 0


def _load(args: argparse.Namespace) -> tuple[list[list[Run]], DiffDrive, float | None]:
    """The runs (one group per OptiOdom folder; the CSV files one group: repeats of one
    path, as the noise fit needs them), the nominal robot and the UMBmark side (flag, else
    metadata)."""
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import read_run_csv, read_set

    groups: list[list[Run]] = []
    side = args.side
    meta_robot = None
    if args.optiodom:
        for d in args.optiodom:
            st = read_set(d)
            meta_robot = meta_robot or st.robot()
            side = side if side is not None else st.side
            groups.append(list(st.runs))
    else:
        groups = [[read_run_csv(f) for f in args.csv]]
    given = {k: getattr(args, k) for k in GEOMETRY}
    if meta_robot is None:
        missing = [f"--{k.replace('_', '-')}" for k, v in given.items() if v is None]
        if missing:
            raise CliError(f"plain CSV runs need {', '.join(missing)}")
        return groups, DiffDrive(*(float(v) for v in given.values())), side
    robot = DiffDrive(*(v if v is not None else getattr(meta_robot, k) for k, v in given.items()))
    return groups, robot, side


def _fit(
    args: argparse.Namespace, groups: list[list[Run]], robot: DiffDrive, side: float | None
) -> dict[str, object]:
    from odokit.calibration.noise import fit_noise, group_from_runs
    from odokit.calibration.runs import GROUND_TRUTH_SIGMA
    from odokit.calibration.trajectory import calibrate_trajectory
    from odokit.calibration.umbmark import endpoint_errors, umbmark

    runs = [r for g in groups for r in g]
    if args.method == "umbmark":
        return umbmark(runs, robot, side=side).as_dict()
    if args.method == "trajectory":
        return calibrate_trajectory(runs, robot, window=args.window).as_dict()
    ng = []
    for g in groups:
        for sense in ("cw", "ccw"):
            rs = [r for r in g if r.sense == sense]
            if rs:
                ng.append(
                    group_from_runs(
                        endpoint_errors(rs, robot),
                        [r.wheel_distances(robot) for r in rs],
                        robot.wheel_base,
                    )
                )
    return fit_noise(ng, gt_sigma=GROUND_TRUTH_SIGMA).as_dict()


def _write_robot(args: argparse.Namespace, robot: DiffDrive, res: dict[str, object]) -> None:
    from odokit.core.error_model import WheelNoise
    from odokit.io.robot_file import write_robot

    if args.method == "noise":
        noise = WheelNoise(num(res["k_left"]), num(res["k_right"]))
        comment = "noise constants by odokit calibrate noise"
        write_robot(args.write_robot, robot, noise, force=args.force, comment=comment)
        return
    new = robot.with_parameters(
        wheel_base=num(res["wheel_base"]),
        left_diameter=num(res["left_diameter"]),
        right_diameter=num(res["right_diameter"]),
    )
    comment = f"by odokit calibrate {args.method}"
    write_robot(args.write_robot, new, force=args.force, comment=comment)

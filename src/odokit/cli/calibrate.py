"""``odokit calibrate``: systematic (umbmark, trajectory) or random (noise) odometry errors."""

from __future__ import annotations

import argparse
import itertools
import math
from typing import TYPE_CHECKING

from odokit.cli._calibrate_drive import add_drive_options, refuse_drive_options, run_drive
from odokit.cli._calibrate_robot import (
    add_robot_options,
    check_robot_options,
    fmt,
    geometry_rows,
    run_robot,
    undetermined,
)
from odokit.cli._inputs import Progress, add_run_sources, run_sources_of
from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    apply_robot_file,
    count,
    finite,
    num,
    show_progress,
)
from odokit.cli._run_inputs import load_runs

if TYPE_CHECKING:
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import OptiOdomRun as Run

NAME = "calibrate"

EPILOG = """\
examples, on the real robot shipped with odokit (--bundled all: its December runs):
  odokit calibrate robot --bundled all -o robot.toml
  odokit calibrate robot --check --bundled all
any drive with a [drive] robot file (its logs and ground truth, CSV t,x,y,theta), here
on the simulated Ackermann example:
  odokit example-data --drive ackermann c
  odokit calibrate drive --robot c/robot.toml --log c/log.csv --truth c/ground_truth.csv -o c.toml
  (a noise the runs do not determine, a gyro's: add --fit-noise none to fit the systematic
  parameters alone, the robot file's [noise] held and written unchanged)
the steps one by one (for experts):
  odokit calibrate umbmark --bundled square --json
  odokit calibrate trajectory --bundled all --write-robot robot.toml
  odokit calibrate noise --bundled all --robot robot.toml --write-robot noise.toml --same-conditions
your own runs: --optiodom DIR [DIR ...] (OptiOdom set folders), or --csv FILE [FILE ...]
  once per recording set (plain CSV runs: a header with t,x,y,theta,ticks_left,ticks_right,
  ticks as increments, ground truth relative to the start; the geometry from --robot FILE
  or --wheel-base, --left-diameter, --right-diameter and --ticks-per-rev); calibrate robot
  needs 3 sets or more (days, floors, loads), else --same-conditions"""

SLIP = ("along", "turn_along", "turn_heading")


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="calibrate systematic (umbmark, trajectory) or random (noise) odometry errors",
        description="Calibrate from runs with ground truth. 'robot': the whole calibration "
        "(trajectory, noise with its selection, leave-one-set-out validation), writing a "
        "robot file with its provenance only if the runs determine the model (else exit 2, "
        "saying what to record). For experts: UMBmark from square runs in both "
        "senses; trajectory calibration (weighted least squares over windows of whole "
        "runs) of both wheel diameters and the wheel base; or the maximum-likelihood noise "
        "fit (give the calibrated parameters). Nominal parameters default to the OptiOdom "
        "metadata. 'drive': any drive's parameters and noise from its logs with ground truth "
        "(--robot FILE with a [drive] table, --log, --truth), refused (exit 2) when the logs "
        "do not determine them.",
        epilog=EPILOG,
        parents=[parents.robot, parents.force, parents.json, parents.progress],
    )
    p.add_argument("method", choices=["robot", "drive", "umbmark", "trajectory", "noise"])
    add_run_sources(
        p,
        "plain CSV runs (see below), one recording set per --csv: repeat it for each set "
        "(day, floor, load); for noise --fit repeats, each --csv the repeats of one path",
        required=False,  # calibrate drive reads --log and --truth instead
    )
    _add_geometry(p)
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
        help="trajectory, drive: samples per window (a count of samples; default 40)",
    )
    p.add_argument(
        "--write-robot",
        metavar="FILE",
        default=None,
        help="write the calibrated robot description (TOML; --force overwrites it)",
    )
    _add_noise_options(p)
    add_robot_options(p)
    add_drive_options(p)
    return p


def _add_noise_options(p: argparse.ArgumentParser) -> None:
    """The clock alignment and the noise fit's method."""
    p.add_argument(
        "--align-clocks",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="trajectory and noise --fit runs: remove each run's clock offset between "
        "ground truth and encoders first, estimated from its headings and distances "
        "(default on)",
    )
    p.add_argument(
        "--fit",
        choices=["runs", "repeats"],
        default="runs",
        help="noise: 'runs' (default) maximum likelihood over runs of any kind, wheel noise "
        "plus the slip terms the runs justify, each run's clock offset removed; 'repeats' "
        "Chong & Kleeman's k_left, k_right from the spread of repeated runs of one path",
    )
    p.add_argument(
        "--every",
        type=finite,
        default=None,
        metavar="S",
        help="noise --fit runs: fit the whole motion, as windows of S (s) each seen from its "
        "start (default: the errors at the standstills; see docs/validation.md for what "
        "windows show on the bundled robot)",
    )


def _add_geometry(p: argparse.ArgumentParser) -> None:
    """The nominal geometry of plain CSV runs (beside --wheel-base)."""
    p.add_argument(
        "--left-diameter", type=finite, default=None, metavar="D", help="left wheel diameter, m"
    )
    p.add_argument(
        "--right-diameter", type=finite, default=None, metavar="D", help="right wheel diameter, m"
    )
    p.add_argument(
        "--ticks-per-rev",
        type=finite,
        default=None,
        metavar="T",
        help="encoder resolution, ticks/rev (ticks per wheel revolution)",
    )


def run(args: argparse.Namespace) -> int:
    import json

    from odokit.io.outputs import check_output

    if args.method == "drive":
        return run_drive(args)
    refuse_drive_options(args)
    if not (args.optiodom or args.csv or args.bundled):
        raise CliError(f"calibrate {args.method}: one of --optiodom, --csv, --bundled is required")
    sources = run_sources_of(args)
    apply_robot_file(args)
    check_robot_options(args)
    if args.method == "robot":
        return run_robot(args, sources)
    if args.every is not None and (args.method != "noise" or args.fit != "runs"):
        raise CliError("--every applies to calibrate noise --fit runs only")
    if args.every is not None and not args.every > 0:
        raise CliError(f"--every must be a positive number of seconds, got {args.every!r}")
    if args.write_robot:  # before the work: a refused output fails at once
        inputs = (args.robot, *sources.folders, *sources.files)
        check_output(
            args.write_robot, kind="robot", force=args.force, inputs=inputs, name="--write-robot"
        )
    steps = len(sources.folders) + len(sources.csv_sets()) + 1
    with Progress(show_progress(args), steps, unit="step", desc=NAME) as bar:
        groups, labels, robot, side = load_runs(args, sources, bar)
        bar.update(0, f"{args.method} fit")
        res = _fit(args, groups, labels, robot, side)
        bar.update(1)
    if args.write_robot:
        _write_robot(args, robot, res, groups)
    if args.json:
        print(json.dumps(res))
    else:
        print(result_table(args.method, res))
    return 0


def _refuse_undetermined(
    args: argparse.Namespace, robot: DiffDrive, groups: list[list[Run]], res: dict[str, object]
) -> None:
    """calibrate noise --write-robot: the identifiability decision of calibrate robot (the
    kinds of motion for --fit repeats, which fits one path): refuse an undetermined robot
    unless --conservative."""
    ident = getattr(args, "identifiability", None)
    if ident is None:
        from odokit.calibration.motions import coverage

        cover = coverage([r for g in groups for r in g], robot)
        reason, fatal = cover.lack(), True
    else:
        reason, fatal = ident.reason, ident.fatal
    if reason and (fatal or not args.conservative):
        raise CliError(undetermined(args.write_robot, reason, fatal=fatal, method="noise"))


def _fit(
    args: argparse.Namespace,
    groups: list[list[Run]],
    labels: list[tuple[str, str]],
    robot: DiffDrive,
    side: float | None,
) -> dict[str, object]:
    from odokit.calibration.noise import fit_noise, group_from_runs
    from odokit.calibration.runs import GROUND_TRUTH_SIGMA, run_kind
    from odokit.calibration.trajectory import calibrate_trajectory
    from odokit.calibration.umbmark import endpoint_errors, umbmark

    runs = [r for g in groups for r in g]
    if args.method == "umbmark":
        return umbmark(runs, robot, side=side).as_dict()
    if args.method == "trajectory":
        if args.align_clocks:
            runs = _aligned(runs, robot)
        return calibrate_trajectory(runs, robot, window=args.window).as_dict()
    if args.fit == "runs":
        return _fit_runs(args, groups, labels, robot)
    ng = []
    for (set_kind, _), g in zip(labels, groups, strict=True):
        kinds = [run_kind(set_kind, r) for r in g]  # an ivanjko set's lines, turns apart
        for sense, kind in itertools.product(("cw", "ccw"), dict.fromkeys(kinds)):
            rs = [r for r, k in zip(g, kinds, strict=True) if r.sense == sense and k == kind]
            if rs:
                ng.append(
                    group_from_runs(
                        endpoint_errors(rs, robot),
                        [r.wheel_distances(robot) for r in rs],
                        robot.wheel_base,
                    )
                )
    return fit_noise(ng, gt_sigma=GROUND_TRUTH_SIGMA).as_dict()


def _aligned(runs: list[Run], robot: DiffDrive) -> list[Run]:
    from odokit.calibration.clock import align_run, estimate_clocks
    from odokit.calibration.runs import check_runs

    check_runs(runs, robot=robot)  # before the clocks: runs of another robot, named
    clocks = estimate_clocks(runs, robot)
    return [align_run(r, c) for r, c in zip(runs, clocks, strict=True)]  # type: ignore[misc]


def _fit_runs(
    args: argparse.Namespace,
    groups: list[list[Run]],
    labels: list[tuple[str, str]],
    robot: DiffDrive,
) -> dict[str, object]:
    """``calibrate noise --fit runs``: each run clock-aligned, then the likelihood fit with
    the pre-registered forward selection (:func:`odokit.calibration.error_fit`)."""
    from odokit.calibration.error_fit import fit_error_model
    from odokit.calibration.runs import run_kind

    runs, kinds, names = [], [], []
    for (set_kind, set_id), g in zip(labels, groups, strict=True):
        for r in g:
            runs.append(r)
            kinds.append(run_kind(set_kind, r))
            names.append(set_id)
    if args.align_clocks:
        runs = _aligned(runs, robot)
    fit = fit_error_model(runs, robot, kinds=kinds, groups=names, every=args.every)
    if args.write_robot:  # the same decision as calibrate robot's, before the file is written
        from odokit.calibration.error_fit.identifiability import judge

        args.identifiability = judge(runs, robot, fit)
        args.fitted = fit
    res = fit.as_dict()
    params = {k: v for k, v in fit.noise.parameters().items() if k in fit.terms}
    res.update(params)
    for k in params:
        ci = fit.intervals.get(k, (math.nan, math.nan))
        res[f"{k}_ci"] = [v if math.isfinite(v) else None for v in ci]
    res["runs"] = len(runs)
    res["fit"] = "runs"
    return res


def _write_robot(
    args: argparse.Namespace,
    robot: DiffDrive,
    res: dict[str, object],
    groups: list[list[Run]],
) -> None:
    from odokit.core.error_model import SlipNoise, WheelNoise
    from odokit.io.robot_file import write_robot

    if args.method == "noise":
        _refuse_undetermined(args, robot, groups, res)
        if args.conservative:  # the upper ends of the intervals
            ends = {k: res.get(f"{k}_ci") for k in ("k_left", "k_right", *SLIP)}
            res = {k: v[1] for k, v in ends.items() if isinstance(v, list) and k in res}
            if any(v is None for v in res.values()):
                raise CliError("no conservative file: a noise term has no upper end")
        wheels = WheelNoise(num(res["k_left"]), num(res["k_right"]))
        slip = SlipNoise(*(num(res.get(k, 0.0)) for k in SLIP))
        noise = wheels + slip if slip else wheels
        comment = "noise constants by odokit calibrate noise"
        if args.conservative:
            comment += " --conservative (the upper ends of their 95 % intervals)"
        comment += (
            " --same-conditions: no between-set term, the covariance holds only where the "
            "calibration's day, floor and load repeat"
        )
        write_robot(args.write_robot, robot, noise, force=args.force, comment=comment)
        return
    determined = res.get("determined")
    loose = [k for k, ok in determined.items() if not ok] if isinstance(determined, dict) else []
    if loose:  # a geometry the runs do not determine is no robot to write
        raise CliError(
            f"calibrate {args.method}: not writing {args.write_robot}: the runs do not "
            f"determine {', '.join(loose)} (record runs that drive straight and turn both "
            "ways; or a nominal geometry nearer the robot's)"
        )
    new = robot.with_parameters(
        wheel_base=num(res["wheel_base"]),
        left_diameter=num(res["left_diameter"]),
        right_diameter=num(res["right_diameter"]),
    )
    comment = f"by odokit calibrate {args.method}"
    write_robot(args.write_robot, new, force=args.force, comment=comment)


# ----------------------------------------------------------------- the printed results
def _pair(v: object, fmt: str = "{:.1f}", scale: float = 1e3) -> str:
    vals = v if isinstance(v, list) else []
    return ", ".join(fmt.format(num(x) * scale) for x in vals)


def _umbmark_rows(res: dict[str, object]) -> list[tuple[str, str, str]]:
    after = res["emax_after"]
    return [
        *geometry_rows(res),
        ("alpha (turn error)", fmt(res["alpha"]), "rad"),
        ("beta (curvature error)", fmt(res["beta"]), "rad"),
        ("E_d (diameter ratio R/L)", f"{num(res['e_d']):.6f}", "(ratio)"),
        ("E_b (wheel-base factor)", f"{num(res['e_b']):.6f}", "(ratio)"),
        ("centre of gravity cw (x, y)", _pair(res["cg_cw"]), "mm"),
        ("centre of gravity ccw (x, y)", _pair(res["cg_ccw"]), "mm"),
        ("E_max,syst before", f"{num(res['emax_before']) * 1e3:.1f}", "mm"),
        ("E_max,syst after", "n/a" if after is None else f"{num(after) * 1e3:.1f}", "mm"),
        ("square side", f"{num(res['side']):.3f}", "m"),
    ]


def _trajectory_rows(res: dict[str, object]) -> list[tuple[str, str, str]]:
    from odokit.core.stats import correlation

    cov = res["cov"]
    if not isinstance(cov, list):  # pragma: no cover - the fit's result has its rows
        raise CliError(f"expected the covariance's rows, got {cov!r}")
    corr = correlation(cov)  # NaN where a parameter has no spread
    det = res["determined"]
    undetermined = [k for k, ok in det.items() if not ok] if isinstance(det, dict) else []
    return [
        *geometry_rows(res),
        ("correlation L-R, L-B, R-B", f"{corr[0, 1]:.2f}, {corr[0, 2]:.2f}, {corr[1, 2]:.2f}", ""),
        ("chi2 / dof", f"{num(res['chi2']):.1f} / {res['dof']}", ""),
        ("reduced chi2", f"{num(res['reduced_chi2']):.3g}", ""),
        ("singular values (relative)", _pair(res["singular_values"], "{:.3g}", 1.0), ""),
        ("not determined", ", ".join(undetermined) or "none", ""),
        ("windows", str(res["windows"]), "(count)"),
    ]


def _noise_rows(res: dict[str, object]) -> list[tuple[str, str, str]]:
    from odokit.io.robot_file import NOISE_UNITS

    rows = []
    for key, unit in NOISE_UNITS.items():
        if key not in res:
            continue
        ci = res.get(f"{key}_ci")
        lo, hi = ci if isinstance(ci, list) else (math.nan, math.nan)
        rows.append((key, fmt(res[key], 3), unit))
        ends = ["n/a" if v is None else fmt(v, 3) for v in (lo, hi)]
        rows.append((f"{key} 95 % interval", f"{ends[0]} to {ends[1]}", unit))
    if res.get("fit") == "runs":
        gt = res["gt_sigma"]
        if isinstance(gt, list):
            rows.append(("ground truth noise, position", f"{num(gt[0]) * 1e3:.3g}", "mm"))
            rows.append(("ground truth noise, heading", f"{num(gt[1]) * 1e3:.3g}", "mrad"))
        slip = [k for k in ("along", "turn_along", "turn_heading") if k in res]
        rows.append(("slip terms selected", ", ".join(slip) or "none", ""))
        clock = res["start_clock"]
        if isinstance(clock, list):
            rows.append(("start clock sd after alignment", f"{num(clock[1]) * 1e3:.3g}", "ms"))
    return [*rows, ("runs", str(res["runs"]), "(count)")]


def result_table(method: str, res: dict[str, object]) -> str:
    """The results of ``calibrate METHOD`` as a table: quantity, value, unit."""
    rows = {"umbmark": _umbmark_rows, "trajectory": _trajectory_rows, "noise": _noise_rows}[method](
        res
    )
    width = max(len(v) for _, v, _ in rows)
    lines = [f"calibrate {method}", f"{'quantity':<30} {'value':>{width}}  unit"]
    lines += [f"{k:<30} {v:>{width}}  {u}".rstrip() for k, v, u in rows]
    return "\n".join(lines)

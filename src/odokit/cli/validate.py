"""``odokit validate``: is a robot file's covariance honest on runs with ground truth?"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from odokit.cli._inputs import Progress, add_run_sources, robot_and_noise, run_sources_of
from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    add_gt_sigma,
    finite,
    output_options,
    show_progress,
    sigmas,
)

if TYPE_CHECKING:
    from odokit.calibration.validation import KindScore, Validation
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import OptiOdomRun, RunSources

NAME = "validate"

EPILOG = """\
examples, on the real robot shipped with odokit: calibrate on its December 2020 runs, then
score on the June 2020 runs of the same robot, which the calibration never saw:
  odokit calibrate robot --bundled all -o robot.toml
  odokit validate --bundled all --day 2020-06 --robot robot.toml --fix-every 10
your own runs: --optiodom DIR [DIR ...] (OptiOdom set folders) or --csv FILE [FILE ...]
  (plain CSV runs with a header t,x,y,theta,ticks_left,ticks_right, ticks as increments,
  ground truth relative to the start; one group per --csv)"""


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="score a robot file's covariance on runs with ground truth (per kind of run)",
        description="Dead-reckon each run with the robot file's geometry and error model, "
        "after removing the run's clock offset between ground truth and encoders (estimated "
        "from its headings), and score the end pose error by its NEES under the predicted "
        "covariance plus the ground truth's noise: per kind of run, the share of runs inside "
        "the 95 % region, mean and median NEES, RMS end errors; with --fix-every, the same "
        "for the EKF with ground-truth fixes. An honest covariance puts about 95 % of runs "
        "inside with mean NEES about 3.",
        epilog=EPILOG,
        parents=[
            parents.robot_file,
            parents.json,
            parents.progress,
            output_options(required=False, metavar="CSV", help="per-run scores (CSV)"),
        ],
    )
    add_run_sources(p, "plain CSV runs (see below)")
    _add_scoring_options(p)
    return p


def _add_scoring_options(p: argparse.ArgumentParser) -> None:
    """The EKF's fixes and the ground truth's and the clock's noise."""
    p.add_argument(
        "--fix-every",
        type=finite,
        default=None,
        metavar="S",
        help="also score the EKF with ground-truth pose fixes every S s",
    )
    p.add_argument(
        "--fix-sigma",
        type=sigmas,
        default=None,
        metavar="SX,SY,STHETA",
        help="the fixes' noise, standard deviations of x, y in m and theta in rad, each in "
        "1e-6..1e3 (default 0.01,0.01,0.02)",
    )
    p.add_argument(
        "--start-clock-sd",
        type=finite,
        default=None,
        metavar="S",
        help="the start clock's uncertainty after alignment, 0..1 s (default each run's own "
        "alignment standard error; `calibrate noise` reports the fitted residual, tau)",
    )
    p.add_argument(
        "--lever-arm",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="estimate the ground-truth marker's offset from the axle centre from the runs "
        "that end turned, remove it and add its uncertainty (default; an estimate beyond 2 m "
        "by more than 2 sd is refused)",
    )
    add_gt_sigma(p)


def _load(
    sources: RunSources, bar: Progress, robot: DiffDrive
) -> tuple[list[OptiOdomRun], list[str], list[str]]:
    """The runs, each run's kind (a plain CSV run's by what it holds) and group (its set's
    id, or its --csv set's first file)."""
    from odokit.calibration.motions import kind_of_run
    from odokit.io.optiodom import read_run_groups

    runs: list[OptiOdomRun] = []
    kinds: list[str] = []
    groups: list[str] = []
    bar.update(0, "reading the runs")
    for g in read_run_groups(sources):
        runs += g.runs
        kinds += [kind_of_run(g.kind, r, robot) for r in g.runs]
        groups += [g.name] * len(g.runs)
        bar.update(1)
    return runs, kinds, groups


# --start-clock-sd's bound: a residual clock error after alignment of a second is none at all,
# and 14.6 (the ms that calibrate robot prints, given as s) read as believable scores
MAX_START_CLOCK_SD = 1.0


def _check(args: argparse.Namespace) -> None:
    if args.fix_every is not None and args.fix_every <= 0:
        raise CliError(f"--fix-every must be > 0 s, got {args.fix_every:g}")
    if args.start_clock_sd is not None and not 0 <= args.start_clock_sd <= MAX_START_CLOCK_SD:
        # the library takes up to a minute (MAX_CLOCK_SD); a residual after alignment is ms
        raise CliError(
            f"--start-clock-sd must be in 0..{MAX_START_CLOCK_SD:g} s (the residual start "
            f"clock error after alignment, in s; calibrate robot prints it in ms), got "
            f"{args.start_clock_sd:g}"
        )


def run(args: argparse.Namespace) -> int:
    import json

    from odokit.calibration.validation import FIX_SIGMA, validate
    from odokit.io.outputs import check_output

    _check(args)
    robot, noise = robot_and_noise(args, NAME)
    sources = run_sources_of(args)
    if args.output:
        inputs = (args.robot, *sources.folders, *sources.files)
        check_output(args.output, kind="validation", force=args.force, inputs=inputs)
    steps = len(sources.folders) + len(sources.csv_sets()) + 1
    with Progress(show_progress(args), steps, unit="step", desc=NAME) as bar:
        runs, kinds, groups = _load(sources, bar, robot)
        bar.update(0, "scoring")
        res = validate(
            runs,
            kinds,
            groups,
            robot,
            noise,
            gt_sigma=args.gt_sigma,
            fix_every=args.fix_every,
            start_clock_sd=args.start_clock_sd,
            fix_sigma=args.fix_sigma or FIX_SIGMA,
            lever_arm=args.lever_arm,
            systematic=args.systematic,  # the robot file's [systematic] (robot_and_noise)
        )
        bar.update(1)
    if args.output:
        _write_csv(args.output, res, args.force)
    print(json.dumps(res.as_dict(), allow_nan=False) if args.json else table(res))
    return 0


def _write_csv(path: str, res: Validation, force: bool) -> None:
    from odokit.io.outputs import VALIDATION_HEADER, atomic_file

    def cell(v: object) -> str:
        if v is None:
            return ""
        if isinstance(v, bool):
            return str(int(v))
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    def se(v: float) -> str:  # an undetermined clock's standard error: no number, as in --json
        return cell(v) if math.isfinite(v) else ""

    with atomic_file(path, "w", newline="", force=force, kind="validation") as f:
        f.write(VALIDATION_HEADER + "\n")
        for r in res.runs:
            row = (
                r.name, r.group, r.kind, r.nees, r.inside, r.position_error, r.heading_error,
                r.clock_offset, se(r.clock_offset_se), r.clock_rate, r.ekf_nees_mean,
                r.ekf_inside, r.ekf_samples,
            )  # fmt: skip
            f.write(",".join(cell(v) for v in row) + "\n")


def _row(k: KindScore, fixes: bool = False) -> str:
    ekf = "  (no run lasts past its first fix)" if fixes else ""
    if k.ekf_nees_mean is not None and k.ekf_inside is not None:
        ekf = f"  {k.ekf_inside * 100:5.1f} %  {k.ekf_nees_mean:6.2f}"
    return (
        f"{k.kind:<9} {k.runs:>4}  {k.inside * 100:5.1f} % +- {k.inside_se * 100:4.1f}"
        f"  {k.nees_mean:6.2f}  {k.nees_median:6.2f}  {k.rms_position * 1e3:7.1f}"
        f"  {k.rms_heading * 1e3:7.1f}  {' '.join(f'{z:4.2f}' for z in k.whitened_rms)}{ekf}"
    )


def table(res: Validation) -> str:
    """The per-kind scores as a text table (the default output of ``odokit validate``)."""
    ekf = "  EKF in    NEES" if res.pooled.ekf_nees_mean is not None else ""
    lines = [
        "validate: end poses against the predicted 95 % region (honest: ~95 % inside, NEES ~3)",
        f"{'kind':<9} {'runs':>4}  {'inside 95 %':>13}  {'NEES':>6}  {'median':>6}"
        f"  {'RMS mm':>7}  {'RMS mrad':>7}  {'z rms x, y, th':<14}{ekf}",
    ]
    lines += [_row(k, bool(ekf)) for k in (*res.kinds, res.pooled)]
    offs = [r.clock_offset for r in res.runs if math.isfinite(r.clock_offset_se)]
    unknown = len(res.runs) - len(offs)
    note = (
        f"; {unknown} undetermined (too short, too still, or failing their checks)"
        if unknown
        else ""
    )
    lines.append(
        f"clock offsets GT - encoders: median {sorted(offs)[len(offs) // 2] * 1e3:.1f} ms, "
        f"range {min(offs) * 1e3:.1f} to {max(offs) * 1e3:.1f} ms (removed){note}"
        if offs
        else "clock offsets GT - encoders: undetermined (too short, too still, or failing checks)"
    )
    return "\n".join(lines)

"""``odokit validate``: is a robot file's covariance honest on runs with ground truth?"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from odokit.cli._inputs import Progress, add_run_sources, robot_and_noise
from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    finite,
    output_options,
    show_progress,
)

if TYPE_CHECKING:
    from odokit.studies.validation import KindScore, Validation

NAME = "validate"

EPILOG = """\
examples, on the real robot shipped with odokit: calibrate on its December 2020 runs, then
score on the June 2020 runs of the same robot, which the calibration never saw:
  odokit calibrate robot --bundled all -o robot.toml
  odokit validate --bundled all --day 2020-06 --robot robot.toml --fix-every 10
your own runs: --optiodom DIR [DIR ...] (OptiOdom set folders) or --csv FILE [FILE ...]
  (plain CSV runs with a header t,x,y,theta,ticks_left,ticks_right, ticks as increments,
  ground truth relative to the start; one group per file)"""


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
        type=finite,
        nargs=3,
        default=None,
        metavar=("SX", "SY", "STH"),
        help="the fixes' noise, m m rad (default 0.01 0.01 0.02)",
    )
    p.add_argument(
        "--start-clock-sd",
        type=finite,
        default=None,
        metavar="S",
        help="the start clock's uncertainty after alignment, s (default each run's own "
        "alignment standard error; `calibrate noise` reports the fitted residual, tau)",
    )
    p.add_argument(
        "--gt-sigma",
        type=finite,
        nargs=2,
        default=None,
        metavar=("SXY", "STH"),
        help="the ground truth's noise, m rad (default 0.001 0.002)",
    )


def _load(args: argparse.Namespace, bar: Progress) -> tuple[list[object], list[str], list[str]]:
    from odokit.io.optiodom import bundled_set_dirs, read_run_csv, read_set
    from odokit.studies.validation import run_kind

    if args.bundled:
        kind = None if args.bundled == "all" else args.bundled
        args.optiodom = [str(d) for d in bundled_set_dirs(kind, args.day)]
    runs: list[object] = []
    kinds: list[str] = []
    groups: list[str] = []
    if args.optiodom:
        for d in args.optiodom:
            bar.update(0, f"reading {d}")
            st = read_set(d)
            for r in st.runs:
                runs.append(r)
                kinds.append(run_kind(st.kind or "run", r))
                groups.append(st.set_id)
            bar.update(1)
    else:
        for f in args.csv:
            r = read_run_csv(f)
            runs.append(r)
            kinds.append("run")
            groups.append(r.name)
        bar.update(1)
    return runs, kinds, groups


def _check(args: argparse.Namespace) -> None:
    if args.fix_every is not None and args.fix_every <= 0:
        raise CliError(f"--fix-every must be > 0 s, got {args.fix_every:g}")
    for flag, v in (("--fix-sigma", args.fix_sigma), ("--gt-sigma", args.gt_sigma)):
        if v is not None and min(v) <= 0:
            raise CliError(f"{flag} must be > 0, got {' '.join(f'{x:g}' for x in v)}")
    if args.start_clock_sd is not None and args.start_clock_sd < 0:
        raise CliError(f"--start-clock-sd must be >= 0 s, got {args.start_clock_sd:g}")


def run(args: argparse.Namespace) -> int:
    import json

    from odokit.io.outputs import check_output
    from odokit.studies.validation import FIX_SIGMA, validate

    _check(args)
    robot, noise = robot_and_noise(args, NAME)
    if args.output:
        inputs = (args.robot, *(args.csv or ()), *(args.optiodom or ()))
        check_output(args.output, kind="validation", force=args.force, inputs=inputs)
    steps = len(args.optiodom or ()) + (1 if args.csv else 0) + 1
    with Progress(show_progress(args), steps, unit="step", desc=NAME) as bar:
        runs, kinds, groups = _load(args, bar)
        bar.update(0, "scoring")
        res = validate(
            runs,  # type: ignore[arg-type]
            kinds,
            groups,
            robot,
            noise,
            gt_sigma=tuple(args.gt_sigma) if args.gt_sigma else None,
            fix_every=args.fix_every,
            start_clock_sd=args.start_clock_sd,
            fix_sigma=tuple(args.fix_sigma) if args.fix_sigma else FIX_SIGMA,
        )
        bar.update(1)
    if args.output:
        _write_csv(args.output, res)
    print(json.dumps(res.as_dict()) if args.json else table(res))
    return 0


def _write_csv(path: str, res: Validation) -> None:
    from odokit.io.outputs import VALIDATION_HEADER, atomic_file

    def cell(v: object) -> str:
        if v is None:
            return ""
        if isinstance(v, bool):
            return str(int(v))
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    with atomic_file(path, "w", newline="") as f:
        f.write(VALIDATION_HEADER + "\n")
        for r in res.runs:
            row = (
                r.name, r.group, r.kind, r.nees, r.inside, r.position_error, r.heading_error,
                r.clock_offset, r.clock_offset_se, r.clock_rate, r.ekf_nees_mean,
                r.ekf_inside, r.ekf_samples,
            )  # fmt: skip
            f.write(",".join(cell(v) for v in row) + "\n")


def _row(k: KindScore) -> str:
    ekf = ""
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
    lines += [_row(k) for k in (*res.kinds, res.pooled)]
    offs = [r.clock_offset for r in res.runs]
    lines.append(
        f"clock offsets GT - encoders: median {sorted(offs)[len(offs) // 2] * 1e3:.1f} ms, "
        f"range {min(offs) * 1e3:.1f} to {max(offs) * 1e3:.1f} ms (removed)"
    )
    return "\n".join(lines)

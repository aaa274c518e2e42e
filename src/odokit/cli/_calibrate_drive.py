"""``odokit calibrate drive``: any drive's parameters and noise from its logs and ground
truth (the flow in :mod:`odokit.io.drive_calibration`; the fit
:func:`odokit.calibration.drive_fit.fit_drive`). Nothing heavy at module level."""

from __future__ import annotations

import argparse
import math

from odokit.cli._options import CliError

__all__ = ["add_drive_options", "refuse_drive_options", "run_drive"]


def add_drive_options(p: argparse.ArgumentParser) -> None:
    """The logs and ground truth of ``calibrate drive``."""
    p.add_argument(
        "--log",
        dest="logs",  # not a LOG argument: the log options of dead-reckon do not apply
        nargs="+",
        metavar="FILE",
        default=None,
        help="drive: the drive's logs (CSV: t and its reading channels, increments per row, "
        "as odokit dead-reckon reads them with a [drive] robot file)",
    )
    p.add_argument(
        "--truth",
        dest="truths",
        nargs="+",
        metavar="FILE",
        default=None,
        help="drive: one ground-truth CSV per log, t,x,y,theta (s, m, rad) at the log's "
        "cycle boundaries (the ground_truth.csv of odokit example-data --drive)",
    )
    p.add_argument(
        "--fit-noise",
        metavar="FIELDS",
        default=None,
        help="drive: the noise fields to fit, comma-separated (default all); the others are "
        "held at the robot file's [noise] values; 'none': the systematic parameters alone, "
        "the noise held known and written unchanged (for runs that do not determine it)",
    )


def refuse_drive_options(args: argparse.Namespace) -> None:
    """``--log`` and ``--truth`` with another method: one line, exit 2."""
    for flag, given in (
        ("--log", args.logs),
        ("--truth", args.truths),
        ("--fit-noise", args.fit_noise),
    ):
        if given:
            raise CliError(f"{flag} applies to calibrate drive, not to calibrate {args.method}")


def _check(args: argparse.Namespace) -> None:
    if not args.robot:
        raise CliError("calibrate drive needs --robot FILE: a robot file with a [drive] table")
    if not args.logs or not args.truths:
        raise CliError("calibrate drive needs --log FILE [FILE ...] and --truth FILE [FILE ...]")
    if len(args.logs) != len(args.truths):
        raise CliError(
            f"calibrate drive: give one --truth file per --log file, got {len(args.logs)} logs "
            f"and {len(args.truths)} ground-truth files"
        )
    others = [f for f, v in (("--optiodom", args.optiodom), ("--csv", args.csv)) if v]
    others += ["--bundled"] if args.bundled else []
    others += ["--check"] if args.check else []
    others += ["--same-conditions"] if args.same_conditions else []
    others += ["--write-robot"] if args.write_robot else []
    if others:
        raise CliError(f"{others[0]} does not apply to calibrate drive")


def _fields(text: str | None) -> tuple[str, ...] | None:
    """``--fit-noise``: None (all), ``()`` for ``none``, else the names."""
    if text is None:
        return None
    if text.strip().lower() == "none":
        return ()
    return tuple(f.strip() for f in text.split(","))


def run_drive(args: argparse.Namespace) -> int:
    """``calibrate drive``: fit, print (``--json``: the fit's ``as_dict``), write ``-o``."""
    import json

    from odokit import __version__
    from odokit.calibration.drive_fit import calibration_table, fit_logged_runs
    from odokit.errors import UndeterminedError
    from odokit.io.drive_calibration import read_drive_runs, write_calibrated_drive
    from odokit.io.outputs import check_output

    _check(args)
    inputs = [args.robot, *args.logs, *args.truths]
    if args.output:  # before the work: a refused output fails at once
        check_output(args.output, kind="robot", force=args.force, inputs=inputs, name="-o")
    df, runs = read_drive_runs(args.robot, args.logs, args.truths)
    assert df.noise is not None  # read_drive_runs requires [noise]
    fields = _fields(args.fit_noise)
    try:
        got = fit_logged_runs(
            df.drive, df.noise, runs, fit=fields, window=args.window, conservative=args.conservative
        )
    except UndeterminedError as exc:
        where = f"not writing {args.output}: " if args.output else ""
        noise = [k for k in exc.parameters if k not in df.drive.parameters]
        hints = []
        if noise and fields != ():
            hints.append(
                f"the noise's {', '.join(noise)} not determined: give --fit-noise none to fit "
                "the systematic parameters alone, the robot file's [noise] held"
            )
        if not exc.fatal and not args.conservative:
            hints.append("give --conservative for a deliberately conservative file")
        tail = f" ({', or '.join(hints)})" if hints else ""
        raise CliError(
            f"calibrate drive: {where}the runs do not determine the drive: {exc}{tail}"
        ) from None
    if args.output:
        by = f"odokit {__version__} calibrate drive" + (
            " --conservative" if args.conservative else ""
        )
        by += " --fit-noise none" if fields == () else ""
        table = calibration_table(got, by, [str(p) for p in inputs])
        write_calibrated_drive(
            args.output, got.drive, got.noise, table, inputs=inputs, force=args.force
        )
    if args.json:
        print(json.dumps(got.as_dict()))
    else:
        nf = got.noise_fit
        held = tuple(k for k in nf.names if k not in nf.fitted)
        print(_table(got.drive.kind, got.estimates, got.intervals, got.determined, held))
    return 0


def _table(
    kind: str,
    estimates: dict[str, float],
    intervals: dict[str, tuple[float, float]],
    determined: bool,
    held: tuple[str, ...] = (),
) -> str:
    lines = [f"calibrate drive ({kind})", f"{'name':<24} {'estimate':>13}  95 % interval"]
    for k, v in estimates.items():
        lo, hi = intervals[k]
        ends = ", ".join(f"{x:.6g}" if math.isfinite(x) else str(x) for x in (lo, hi))
        lines.append(f"{k:<24} {v:>13.6g}  {ends}")
    if not determined:
        lines.append("not determined by the runs (--conservative: the upper ends written)")
    if held:
        lines.append(f"noise not fitted, held at the robot file's values: {', '.join(held)}")
    return "\n".join(lines)

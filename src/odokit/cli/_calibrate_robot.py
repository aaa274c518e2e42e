"""``odokit calibrate robot``: the whole calibration in one command (its options, its run,
its table), and what the other methods of ``odokit calibrate`` share with it: the geometry
rows of the tables (the runs and their nominal robot: :mod:`odokit.cli._run_inputs`).

The flow itself is the library's, :func:`odokit.calibration.robot.calibrate_robot`; this
module parses, calls and prints.
"""

from __future__ import annotations

import argparse
import contextlib
import math
from collections.abc import Iterator
from typing import TYPE_CHECKING

from odokit.cli._inputs import Progress
from odokit.cli._options import CliError, num, show_progress
from odokit.cli._run_inputs import load_runs, nominal_robot

if TYPE_CHECKING:
    from odokit.calibration.robot import RobotCalibration
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import OptiOdomRun as Run
    from odokit.io.optiodom import RunSources

__all__ = [
    "add_robot_options",
    "check_robot_options",
    "fmt",
    "geometry_rows",
    "one_condition",
    "robot_table",
    "run_robot",
    "undetermined",
]

NAME = "calibrate"


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """``calibrate robot``'s output, its check mode and the conservative file."""
    p.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        default=None,
        help="robot, drive: the robot file to write (TOML, with a [calibration] table of its "
        "provenance; --force overwrites an earlier robot file)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="robot: only say, before any fit, whether the runs will suffice (the kinds of "
        "motion and a quick information check): exit 0 if so, 2 with what to record if not",
    )
    p.add_argument(
        "--same-conditions",
        action="store_true",
        help="robot: write the file even when the runs show no between-set variation (fewer "
        "than 3 recording sets that determine the geometry on their own); noise "
        "--write-robot: needed (that fit estimates no between-set term). The covariance "
        "then holds only where the calibration's day, floor and load repeat, and the file "
        "says so",
    )
    p.add_argument(
        "--conservative",
        action="store_true",
        help="robot, drive, noise --write-robot: write the upper ends of the noise terms' 95 %% "
        "intervals instead of the estimates, marked as such, when the runs hold every kind "
        "of motion but do not determine the predicted covariance well enough (it cannot "
        "stand in for a kind of motion the runs lack)",
    )


def check_robot_options(args: argparse.Namespace) -> None:
    """The options of one method refused with another (one line, exit 2)."""
    if args.side is not None and args.method != "umbmark":  # it was ignored silently
        raise CliError(f"--side applies to calibrate umbmark, not to calibrate {args.method}")
    if args.method != "robot":
        noise_file = args.method == "noise" and bool(args.write_robot)
        if args.same_conditions and not noise_file:
            raise CliError("--same-conditions applies to calibrate robot and noise --write-robot")
        if noise_file and not args.same_conditions:  # before the work
            from odokit.calibration.robot import MIN_SETS

            raise CliError(
                f"calibrate noise: not writing {args.write_robot}: its covariance would assume "
                "the calibration's day, floor and load repeat (no between-set term: the June "
                "turns on the spot were 57 % inside with such a file, mean NEES 6.9): "
                f"odokit calibrate robot -o FILE estimates the term from {MIN_SETS} or more "
                "recording sets, or give --same-conditions for a file that holds under the "
                "calibration's conditions only"
            )
        for flag, given in (("-o", args.output), ("--check", args.check)):
            if given:
                raise CliError(
                    f"{flag} applies to calibrate robot; calibrate {args.method} writes "
                    "with --write-robot FILE"
                )
        if args.conservative and not (args.method == "noise" and args.write_robot):
            raise CliError("--conservative applies to calibrate robot and noise --write-robot")
        return
    if args.write_robot:
        raise CliError("calibrate robot writes its robot file with -o FILE, not --write-robot")
    for flag, bad in (("--every", args.every is not None), ("--fit repeats", args.fit != "runs")):
        if bad:
            raise CliError(f"{flag} applies to calibrate noise, not to calibrate robot")
    if args.check and (args.output or args.conservative):
        raise CliError(
            "calibrate robot --check fits nothing and writes nothing: drop -o and --conservative"
        )
    if not args.check and not args.output:
        raise CliError("calibrate robot needs -o FILE (the robot file to write), or --check")


def run_sets(
    args: argparse.Namespace, sources: RunSources
) -> tuple[dict[str, list[Run]], dict[str, list[str]]]:
    """The runs by set (an OptiOdom folder, or the files of one --csv) and their kinds."""
    from odokit.calibration.runs import run_kind

    with Progress(False, None, unit="set", desc=NAME) as bar:
        groups, labels, _, _ = load_runs(args, sources, bar)
    sets: dict[str, list[Run]] = {}
    kinds: dict[str, list[str]] = {}
    for (set_kind, set_id), g in zip(labels, groups, strict=True):
        key = set_id if set_id not in sets else f"{set_id} ({len(sets)})"
        sets[key] = g
        if set_kind != "run":  # a plain CSV run's kind: what it holds (the library's default)
            kinds[key] = [run_kind(set_kind, r) for r in g]
    return sets, kinds


def source_names(args: argparse.Namespace) -> list[str] | list[list[str]]:
    if args.bundled:
        return [f"odokit bundled OptiOdom: {args.bundled}, {args.day}"]
    if args.csv:  # one --csv FILE ... a set
        return [[str(f) for f in files] for files in args.csv]
    return [str(x) for x in args.optiodom or ()]  # as the user gave them


def run_robot(args: argparse.Namespace, sources: RunSources) -> int:
    """``calibrate robot``: the flow of :func:`odokit.calibration.robot.calibrate_robot`."""
    import json

    from odokit.io.outputs import check_output

    inputs = (args.robot, *sources.folders, *sources.files)
    if not args.check:  # before the work: a refused output fails at once
        check_output(args.output, kind="robot", force=args.force, inputs=inputs, name="-o")
    sets, kinds = run_sets(args, sources)
    nominal = nominal_robot(args, sources)
    if args.check:
        return _check_mode(args, sets, nominal)
    from odokit.calibration.motions import coverage
    from odokit.calibration.robot import calibrate_robot

    lack = coverage([r for s in sets.values() for r in s], nominal).lack()
    if lack:  # no fit supplies a kind of motion, nor do upper interval ends: refuse at once
        raise CliError(undetermined(args.output, lack, fatal=True))
    days = [args.day] if args.bundled else []
    with (
        Progress(show_progress(args), 4 + len(sets), unit="step", desc=NAME) as bar,
        _not_writing(args.output),
    ):
        res = calibrate_robot(
            sets,
            nominal,
            kinds=kinds or None,
            days=days,
            window=args.window,
            align_clocks=args.align_clocks,
            conservative=args.conservative,
            same_conditions=args.same_conditions,
            progress=lambda step: bar.update(1, step),
        )
    if not res.determined and not args.conservative:
        ident = res.identifiability
        raise CliError(undetermined(args.output, ident.reason, fatal=ident.fatal))
    write_calibrated(args, res, sources)
    if args.json:
        print(json.dumps(res.as_dict()))
    else:
        print(robot_table(res, args.output))
    return 0


def undetermined(path: str, reason: str, *, fatal: bool, method: str = "robot") -> str:
    """The refusal's line: what the runs lack, and whether --conservative can stand in
    (not for a kind of motion or a term with no bound: ``Identifiability.fatal``)."""
    then = (
        "--conservative cannot stand in: upper interval ends widen what the runs measured, "
        "not what they lack"
        if fatal
        else "or give --conservative for a deliberately conservative file"
    )
    return (
        f"calibrate {method}: not writing {path}: the runs do not determine the robot: "
        f"{reason} ({then})"
    )


@contextlib.contextmanager
def _not_writing(path: str) -> Iterator[None]:
    """The library's refusals as the CLI's line: too few recording sets (in the CLI's
    words: its flags), ``conservative`` where it cannot stand in."""
    from odokit.errors import TooFewSetsError, UndeterminedError

    try:
        yield
    except TooFewSetsError as exc:
        raise CliError(f"{NAME} robot: not writing {path}: {one_condition(exc.note)}") from None
    except UndeterminedError as exc:
        more = "" if exc.fatal else " (or give --conservative for a deliberately conservative file)"
        raise CliError(f"{NAME} robot: not writing {path}: {exc}{more}") from None


def _check_mode(args: argparse.Namespace, sets: dict[str, list[Run]], nominal: DiffDrive) -> int:
    """``calibrate robot --check``: before any fit, will these runs suffice?"""
    from odokit.calibration.error_fit.identifiability import check_runs_suffice
    from odokit.calibration.robot import MIN_SETS

    q = check_runs_suffice([r for s in sets.values() for r in s], nominal)
    if not q.determined:
        raise CliError(f"calibrate robot --check: these runs will not suffice: {q.reason}")
    if len(sets) < MIN_SETS and not args.same_conditions:
        why = one_condition(f"{len(sets)} recording set{'s' if len(sets) > 1 else ''}")
        raise CliError(f"calibrate robot --check: these runs will not suffice: {why}")
    held = ", ".join(f"{m} {n}" for m, n in q.coverage.runs_holding.items())
    w = q.widest
    print(
        f"calibrate robot --check: these runs should suffice ({sum(map(len, sets.values()))} "
        f"runs in {len(sets)} sets; runs holding each motion: {held}; widest predicted "
        f"variance at typical values +-{100 * (w.half_width if w else 0):.0f} %)"
    )
    return 0


def one_condition(note: str) -> str:
    """Why runs showing no between-set variation (``note``) are refused, and what to do."""
    from odokit.calibration.robot import MIN_SETS

    return (
        f"the runs cannot show how the geometry moves between days, floors and loads ({note}), "
        "so the covariance would assume the calibration's conditions repeat: record runs of "
        f"every kind in at least {MIN_SETS} recording sets (with --csv, one --csv FILE ... per "
        "set), each determining the geometry on its own, or give --same-conditions for a "
        "file that holds under the calibration's conditions only"
    )


def _systematic_line(res: RobotCalibration) -> str:
    """The [systematic] table in one line: each parameter's sd (total, between sets)."""
    u = res.systematic
    if u is None:
        return f"systematic parameters: {res.systematic_note}"
    between = u.between_sd
    unit = {"left_scale": (1e6, "ppm"), "right_scale": (1e6, "ppm"), "wheel_base": (1e3, "mm")}
    parts = [
        f"{n} {u.sd[n] * unit[n][0]:.3g} {unit[n][1]} ({between[n] * unit[n][0]:.3g} between sets)"
        for n in u.names
    ]
    return f"systematic parameters' sd ({res.systematic_note}): " + "; ".join(parts)


def write_calibrated(args: argparse.Namespace, res: object, sources: RunSources) -> None:
    from odokit import __version__
    from odokit.calibration.robot import RobotCalibration
    from odokit.io.robot_file import write_robot

    assert isinstance(res, RobotCalibration)
    table = {
        "by": f"odokit {__version__} calibrate robot",
        "sources": source_names(args),
        **res.provenance(),
    }
    comment = "by odokit calibrate robot"
    if res.conservative:
        comment += " --conservative: the noise terms at the upper ends of their 95 % intervals"
    if res.systematic is None:  # --same-conditions
        comment += (
            " --same-conditions: no between-set term, the covariance holds only where the "
            "calibration's day, floor and load repeat"
        )
    inputs = (args.robot, *sources.folders, *sources.files)
    write_robot(
        args.output, res.robot, res.noise, force=args.force, comment=comment, inputs=inputs,
        systematic=res.systematic, calibration=table,
    )  # fmt: skip


def fmt(v: object, digits: int = 4) -> str:
    return f"{num(v):.{digits}g}"


def geometry_rows(res: dict[str, object]) -> list[tuple[str, str, str]]:
    std = res.get("std")
    rows = []
    for key, label in (
        ("wheel_base", "wheel base"),
        ("left_diameter", "left wheel diameter"),
        ("right_diameter", "right wheel diameter"),
    ):
        value = f"{num(res[key]):.6f}"  # m, to the micrometre
        if isinstance(std, dict):
            value += f" +- {num(std[key]):.6f}"
        rows.append((label, value, "m"))
    return rows


def robot_table(res: object, path: str) -> str:
    """What ``calibrate robot`` found and wrote, as tables."""
    from odokit.calibration.robot import RobotCalibration
    from odokit.io.robot_file import NOISE_UNITS

    assert isinstance(res, RobotCalibration)
    geo = res.geometry.as_dict()
    rows = geometry_rows(geo)
    params = res.parameters()
    written = res.noise.parameters()
    for k, unit in NOISE_UNITS.items():
        if k not in res.fit.terms:
            continue
        row = params[k]
        ends = ["n/a" if not math.isfinite(num(v)) else fmt(v, 3) for v in (row["lo"], row["hi"])]
        value = fmt(row["value"], 3) + (
            f" (writes {fmt(written[k], 3)})" if res.conservative else ""
        )
        rows.append((k, value, unit))
        rows.append((f"{k} 95 % interval", f"{ends[0]} to {ends[1]}", unit))
    gt = res.fit.gt_sigma
    rows.append(("ground truth noise, position", f"{gt[0] * 1e3:.3g}", "mm"))
    rows.append(("ground truth noise, heading", f"{gt[1] * 1e3:.3g}", "mrad"))
    rows.append(("start clock sd after alignment", f"{res.fit.start_clock[1] * 1e3:.3g}", "ms"))
    lever = res.fit.lever_arm
    if "lever" in res.fit.terms:
        rows.append(("marker lever arm x, y", f"{lever[0] * 1e3:.2f}, {lever[1] * 1e3:.2f}", "mm"))
    w = res.identifiability.widest
    if w is not None:
        rows.append(("widest predicted variance", f"+-{100 * w.half_width:.0f} %", "(95 %)"))
    rows.append(("runs, sets", f"{sum(res.runs_per_set)}, {len(res.sets)}", "(count)"))
    width = max(len(v) for _, v, _ in rows)
    title = "calibrate robot" + (" --conservative" if res.conservative else "")
    lines = [title, f"{'quantity':<30} {'value':>{width}}  unit"]
    lines += [f"{k:<30} {v:>{width}}  {u}".rstrip() for k, v, u in rows]
    nuisance = ", ".join(t for t in res.fit.terms if t not in NOISE_UNITS)
    lines.append(
        f"model: {', '.join(t for t in res.fit.terms if t in NOISE_UNITS)}; nuisance: {nuisance}"
    )
    if w is not None:
        lines.append(f"widest: the {w.component} variance after {w.motion.replace('_', ' ')}")
    lines.append(_systematic_line(res))
    cv = res.cross_validation
    if cv is not None:
        lines += [
            "",
            "leave-one-set-out: end poses inside the 95 % region",
            "kind        runs  inside        mean NEES",
        ]
        for score in (*cv.kinds, cv.pooled):
            share = f"{100 * score.inside:5.1f} % +- {100 * score.inside_se:3.1f}"
            lines.append(f"{score.kind:<10} {score.runs:>5}  {share}  {score.nees_mean:9.2f}")
        lines += [f"note: {n}" for n in cv.notes]
    else:
        lines += ["", "leave-one-set-out: not run (one set only)"]
    lines += ["", f"wrote {path}" + (" (conservative)" if res.conservative else "")]
    return "\n".join(lines)

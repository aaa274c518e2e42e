"""``odokit filter``: an EKF over an encoder log with absolute fixes."""

from __future__ import annotations

import argparse
import math
from typing import Any

from odokit.cli._inputs import robot_and_noise
from odokit.cli._motion import cov0_matrix
from odokit.cli._options import (
    Parents,
    Subparsers,
    add_command,
    add_cov0,
    add_gt_sigma,
    log_columns,
    log_options,
    show_progress,
)

NAME = "filter"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="an EKF over an encoder log with absolute fixes; consistency figures",
        description="Run the extended Kalman filter over a CSV encoder log (t, ticks_left, "
        "ticks_right as increments, or distances d_left, d_right with --distances, or "
        "cumulative counts with --cumulative; optional ground truth gt_x, gt_y, gt_theta), "
        "read and written chunk by chunk, predicting with odokit's "
        "odometry and covariance and correcting with the fixes of a CSV (t,x,y,theta,"
        "var_x,var_y,var_theta; leave theta and var_theta empty for a position-only fix; "
        "times in s, within the log's time span). "
        "A fix between two rows is applied at its own time (that row's arc split there). "
        "Writes the filtered trajectory (.csv, .npz, .tum). With --json, prints the "
        "normalized estimation error squared against the ground truth when present (mean, "
        "median, share inside the 95 % bound; the ground truth's own error, --gt-sigma, "
        "added to the filter's covariance, headings wrapped; rows before the first fix of "
        "an unknown start left out). The start: --pose0 and --cov0 (or --cov0-diag); with "
        "fixes and no --cov0 the start is unknown (x, y variances 1e30 m^2, heading pi^2 "
        "rad^2) and the first fix sets the pose. A fix whose innovation exceeds the gate "
        "(--gate) is rejected; the fixes applied, rejected, without effect and outside the "
        "log's time span are counted.",
        epilog="example:\n  odokit filter log.csv --robot robot.toml --fixes fixes.csv "
        "-o filtered.csv --json",
        parents=[
            parents.robot_file,
            parents.output,
            parents.pose0,
            parents.json,
            parents.progress,
            log_options(),
        ],
    )
    add_cov0(p)
    p.add_argument("log", help="CSV encoder log")
    p.add_argument("--fixes", required=True, metavar="FIXES", help="CSV of absolute fixes")
    p.add_argument(
        "--allow-fixes-outside",
        action="store_true",
        help="apply fixes whose times lie outside the log's time span (refused otherwise: "
        "a fix in another clock or unit)",
    )
    add_gt_sigma(p)
    p.add_argument(
        "--gate",
        type=_gate,
        default=DEFAULT_GATE,
        metavar="P",
        help="reject a fix whose normalized innovation squared exceeds the P quantile "
        "(a probability, dimensionless) of chi-square with the fix's degrees of freedom (2 or 3); "
        "P in (0, 1), or none for "
        f"no gate (default {DEFAULT_GATE})",
    )
    return p


DEFAULT_GATE = 0.999  # odokit.core.ekf.DEFAULT_GATE, without importing numpy for --help


def _gate(text: str) -> float | None:
    """``P`` in (0, 1), or ``none``."""
    if text.strip().lower() == "none":
        return None
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not 0.0 < v < 1.0:
        raise argparse.ArgumentTypeError(
            f"expected a probability in (0, 1) (e.g. 0.999) or none, got {text!r}"
        )
    return v


def run(args: argparse.Namespace) -> int:

    from odokit.core.stats import GROUND_TRUTH_SIGMA
    from odokit.io.fixes import read_fixes
    from odokit.io.log_odometry import filter_log
    from odokit.io.trajectories import TrajectoryWriter

    robot, noise = robot_and_noise(args, NAME)
    fixes = read_fixes(args.fixes)
    writer = TrajectoryWriter(
        args.output, force=args.force, inputs=(args.log, args.fixes, args.robot)
    )
    sigma = GROUND_TRUTH_SIGMA if args.gt_sigma is None else args.gt_sigma
    rows = filter_log(
        args.log,
        robot,
        noise,
        fixes,
        log_columns(args),
        pose0=args.pose0,
        cov0=cov0_matrix(args),  # None: unknown with fixes (the first fix sets the pose)
        gate=args.gate,
        score=args.json,
        gt_sigma=sigma,
        allow_fixes_outside=args.allow_fixes_outside,
        chunk_rows=args.chunk_rows,
        limits=args.limits,  # the robot file's (robot_and_noise)
        systematic=args.systematic,  # its [systematic] table, or None (robot_and_noise)
    )
    values = []  # NEES of each chunk's predictions
    n = 0
    counts = None
    bar = _progress_bar(args)
    try:
        with writer:  # the output appears only if every chunk was written
            for part in rows:
                writer.write(part.t, part.poses, part.covs)
                if part.nees is not None:
                    values.append(part.nees)
                size, counts = part.t.size, part.counts
                n += size
                del part  # not alive while the next chunk is read and run
                if bar is not None:
                    bar.update(size * 24)
    finally:
        if bar is not None:
            bar.close()
    return _report(args, n, counts, len(fixes), values, sigma)


def _report(
    args: argparse.Namespace,
    n: int,
    counts: Any,
    fixes: int,
    values: list[Any],
    sigma: Any,
) -> int:
    """What became of the fixes (``counts``, a :class:`odokit.core.ekf.FixCounts`; None when
    the log had no rows) and, scored, the NEES summary: a line, or JSON with --json."""
    import json

    from odokit.core.stats import nees_summary

    tally = {"fixes_applied": 0, "fixes_rejected": 0, "fixes_no_effect": 0}
    tally |= {"fixes_outside": fixes} if counts is None else counts.as_dict()
    if not args.json:
        print(
            f"wrote {n} filtered poses to {args.output} ({tally['fixes_applied']} fixes "
            f"applied, {tally['fixes_rejected']} rejected by the gate, "
            f"{tally['fixes_no_effect']} without effect, {tally['fixes_outside']} outside "
            "the log's time span)"
        )
        return 0
    out: dict[str, object] = {"samples": n, **tally}
    if values:  # scored: the log has ground truth columns
        out |= nees_summary(values, sigma)
    print(json.dumps(out, allow_nan=False))
    return 0


def _progress_bar(args: argparse.Namespace) -> Any:
    """A progress bar over the log's bytes (about 24 per row), or None (as dead-reckon)."""
    if not show_progress(args):
        return None
    import os

    from tqdm import tqdm

    from odokit.errors import DataFormatError

    try:
        size = os.path.getsize(args.log)
    except OSError as exc:
        raise DataFormatError(f"{args.log}: cannot read: {exc.strerror}") from exc
    return tqdm(total=size, unit="B", unit_scale=True, desc="filter", leave=False)

"""``odokit filter``: an EKF over an encoder log with absolute fixes."""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from odokit.cli._inputs import add_counter_bits, robot_and_noise
from odokit.cli._options import (
    CliError,
    Parents,
    Subparsers,
    add_command,
    add_cov0,
    cov0_matrix,
    show_progress,
)

if TYPE_CHECKING:
    import numpy as np

    from odokit.core.ekf import Fix, FixCounts, LogFilter
    from odokit.core.robot import DiffDrive

NAME = "filter"

GROUND_TRUTH = ("gt_x", "gt_y", "gt_theta")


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
        "var_x,var_y,var_theta; leave theta and var_theta empty for a position-only fix). "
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
        ],
    )
    add_cov0(p)
    p.add_argument("log", help="CSV encoder log")
    p.add_argument("--distances", action="store_true", help="columns are metres")
    p.add_argument("--cumulative", action="store_true", help="ticks are cumulative counts")
    add_counter_bits(p)
    p.add_argument("--fixes", required=True, metavar="FIXES", help="CSV of absolute fixes")
    p.add_argument(
        "--gt-sigma",
        type=_sigmas,
        default=None,
        metavar="SX,SY,STHETA",
        help="standard deviations of the ground truth's own error, m, m, rad, each > 0, "
        "added to the filter's covariance in the NEES (default: the motion-capture values "
        "of odokit.calibration.runs.GROUND_TRUTH_SIGMA, 1e-3,1e-3,2e-3)",
    )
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


def _sigmas(text: str) -> tuple[float, float, float]:
    """``SX,SY,STHETA``: three finite numbers > 0."""
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(math.isfinite(v) and v > 0 for v in vals):
        raise argparse.ArgumentTypeError(
            f"expected three standard deviations SX,SY,STHETA, finite and > 0, got {text!r}"
        )
    return vals[0], vals[1], vals[2]


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from odokit.calibration.runs import GROUND_TRUTH_SIGMA
    from odokit.core.ekf import FixCounts
    from odokit.io.fixes import read_fixes
    from odokit.io.logs import read_columns
    from odokit.io.trajectories import TrajectoryWriter

    if args.counter_bits is not None and (args.distances or not args.cumulative):
        raise CliError("--counter-bits applies to --cumulative tick counts (not --distances)")
    robot, noise = robot_and_noise(args, NAME)
    fixes = read_fixes(args.fixes)
    writer = TrajectoryWriter(
        args.output, force=args.force, inputs=(args.log, args.fixes, args.robot)
    )
    gt = None  # the ground truth beside the log, whole columns (not in a log's time order)
    if args.json and _has_columns(args.log, GROUND_TRUTH):
        gt = np.column_stack(read_columns(args.log, GROUND_TRUTH))
    sigma = np.array(GROUND_TRUTH_SIGMA if args.gt_sigma is None else args.gt_sigma)
    values: list[np.ndarray] = []  # NEES of each chunk's predictions
    ekf: LogFilter | None = None
    n = 0
    bar = _progress_bar(args)
    try:
        with writer:  # the output appears only if every chunk was written
            for t, left, right in _chunks(args, robot):
                if ekf is None:  # counters at zero one cycle before the first row (_chunks)
                    ekf = _log_filter(args, robot, noise, fixes, t)
                poses, covs, p, c = ekf.run(t, left, right)
                writer.write(t, poses, covs)
                if gt is not None:
                    values.append(_chunk_nees(gt[n : n + t.size], p, c, sigma, n))
                n += t.size
                del poses, covs, p, c  # not alive while the next chunk is read and run
                if bar is not None:
                    bar.update(int(t.size * 24))
    finally:
        if bar is not None:
            bar.close()
    counts = FixCounts() if ekf is None else ekf.counts
    if ekf is None:
        counts.outside = len(fixes)
    return _report(args, n, counts, values, sigma)


def _log_filter(
    args: argparse.Namespace, robot: DiffDrive, noise: Any, fixes: list[Fix], t: np.ndarray
) -> LogFilter:
    """The filter, from one cycle before the first row (the second row's cycle length, 1 s
    for a one-row log); with fixes and no --cov0 the start is unknown: the first fix sets
    it."""
    from odokit.core.ekf import UNKNOWN, LogFilter

    t_ref = float(t[0]) - (float(t[1] - t[0]) if t.size > 1 else 1.0)
    cov0 = cov0_matrix(args)
    start = UNKNOWN if cov0 is None and fixes else cov0
    return LogFilter(robot, noise, fixes, t_ref, pose0=args.pose0, cov0=start, gate=args.gate)


def _chunk_nees(
    gt: np.ndarray, p: np.ndarray, c: np.ndarray, sigma: np.ndarray, n: int
) -> np.ndarray:
    """The NEES of a chunk's predictions. The ground truth has its own error: its
    covariance adds to the filter's (else the first samples' near-zero covariance makes
    the mean NEES meaningless); heading error wrapped; the rows of an unknown start before
    its first fix left out (nothing to score)."""
    import numpy as np

    from odokit.core.ekf import position_unknown
    from odokit.core.stats import nees  # scipy: only for the NEES

    known = ~position_unknown(c)
    v = nees(gt[known] - p[known], c[known] + np.diag(sigma**2))
    _finite_nees(v, n + np.flatnonzero(known))
    return v


def _report(
    args: argparse.Namespace,
    n: int,
    counts: FixCounts,
    values: list[np.ndarray],
    sigma: np.ndarray,
) -> int:
    import json

    import numpy as np

    if not args.json:
        print(
            f"wrote {n} filtered poses to {args.output} ({counts.applied} fixes applied, "
            f"{counts.rejected} rejected by the gate, {counts.no_effect} without effect, "
            f"{counts.outside} outside the log's time span)"
        )
        return 0
    out: dict[str, object] = {"samples": n, **counts.as_dict()}
    if values:
        out |= _nees_summary(np.concatenate(values), sigma)
    print(json.dumps(out, allow_nan=False))
    return 0


def _finite_nees(v: np.ndarray, rows: np.ndarray) -> None:
    """Refuse a NEES that overflows float64 (ground truth near 1e160 and beyond)."""
    import numpy as np

    from odokit.errors import OdokitInputError

    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        raise OdokitInputError(
            "Expected the ground truth `gt_x`, `gt_y`, `gt_theta` to give a finite NEES "
            f"against the filter, got {v[bad[0]]} at data row {int(rows[bad[0]]) + 1} (an "
            "error beyond 1e154 m squared overflows float64)"
        )


def _nees_summary(v: np.ndarray, sigma: np.ndarray) -> dict[str, object]:
    import numpy as np

    from odokit.core.stats import CHI2_3DOF_95

    if v.size == 0:
        return {"nees_samples": 0, "gt_sigma": sigma.tolist()}
    return {
        "nees_samples": int(v.size),
        "nees_mean": float(np.sum(v / v.size)),  # not v.mean(): its sum may overflow
        "nees_median": float(np.median(v)),
        "inside_95": float(np.mean(v <= CHI2_3DOF_95)),
        "gt_sigma": sigma.tolist(),
    }


def _chunks(args: argparse.Namespace, robot: DiffDrive) -> Iterator[tuple[np.ndarray, ...]]:
    """``(t, d_left, d_right)`` chunks of the log (:func:`odokit.io.logs.iter_log_chunks`,
    as ``odokit dead-reckon`` reads it). Each row's ticks are the increments of the cycle
    ending at its time: the counters start at zero one cycle before the first row (the
    second row's cycle length; 1 s for a one-row log). A fix between two rows is applied
    at its own time (the row's arc split there, :class:`odokit.core.ekf.LogFilter`); a fix
    before the first cycle at the start pose."""
    import numpy as np

    from odokit.io.logs import LogColumns, iter_log_chunks

    kind = "d" if args.distances else "ticks"
    cols = LogColumns(
        "t", f"{kind}_left", f"{kind}_right", args.distances, args.cumulative, args.counter_bits
    )
    row = 0
    for t, left, right in iter_log_chunks(args.log, cols, _CHUNK_ROWS):
        if not args.distances:
            for name, ticks in ((cols.left, left), (cols.right, right)):
                frac = np.flatnonzero(ticks != np.round(ticks))
                if frac.size:
                    raise CliError(
                        f"odokit filter: expected whole tick counts in `{name}`, got "
                        f"{ticks[frac[0]]} in data row {row + int(frac[0]) + 1}"
                    )
            left, right = robot.wheel_distances(left, right)
        row += t.size
        yield t, left, right


_CHUNK_ROWS = 100_000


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


def _has_columns(path: str, columns: tuple[str, ...]) -> bool:
    from odokit.io.logs import log_header  # a BOM, gzip, non-UTF-8: as the log reader

    return set(columns) <= set(log_header(path))

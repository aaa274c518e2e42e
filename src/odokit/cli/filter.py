"""``odokit filter``: an EKF over an encoder log with absolute fixes."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from odokit.cli._inputs import robot_and_noise
from odokit.cli._options import Parents, Subparsers, add_command

if TYPE_CHECKING:
    import numpy as np

    from odokit.core.ekf import Fix, PoseEKF

NAME = "filter"

GROUND_TRUTH = ("gt_x", "gt_y", "gt_theta")


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    p = add_command(
        subparsers,
        NAME,
        help="an EKF over an encoder log with absolute fixes; consistency figures",
        description="Run the extended Kalman filter over a CSV encoder log (t, ticks_left, "
        "ticks_right; optional ground truth gt_x, gt_y, gt_theta), predicting with odokit's "
        "odometry and covariance and correcting with the fixes of a CSV (t,x,y,theta,"
        "var_x,var_y,var_theta; leave theta and var_theta empty for a position-only fix). "
        "A fix between two rows is applied at its own time (that row's arc split there). "
        "Writes the filtered trajectory (.csv, .npz, .tum). With --json, prints the "
        "normalized estimation error squared against the ground truth when present (mean, "
        "median, share inside the 95 % bound; the ground truth's own error, --gt-sigma, "
        "added to the filter's covariance, headings wrapped).",
        epilog="example:\n  odokit filter log.csv --robot robot.toml --fixes fixes.csv "
        "-o filtered.csv --json",
        parents=[parents.robot_file, parents.output, parents.json],
    )
    p.add_argument("log", help="CSV encoder log")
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
    return p


def _sigmas(text: str) -> tuple[float, float, float]:
    """``SX,SY,STHETA``: three finite numbers > 0."""
    import math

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
    import json

    import numpy as np

    from odokit.calibration.runs import GROUND_TRUTH_SIGMA
    from odokit.core.ekf import PoseEKF
    from odokit.core.stats import CHI2_3DOF_95, nees
    from odokit.io.fixes import read_fixes
    from odokit.io.trajectories import TrajectoryWriter

    robot, noise = robot_and_noise(args, NAME)
    fixes = sorted(read_fixes(args.fixes), key=lambda f: f.t)
    writer = TrajectoryWriter(
        args.output, force=args.force, inputs=(args.log, args.fixes, args.robot)
    )
    t, left, right = _read(args.log, ("t", "ticks_left", "ticks_right"))
    ekf = PoseEKF(robot, noise)
    poses, covs, predicted, applied = _filter(ekf, t, left, right, fixes)
    with writer:
        writer.write(t, poses, covs)
    if not args.json:
        print(f"wrote {t.size} filtered poses to {args.output} ({applied} fixes applied)")
        return 0
    out: dict[str, object] = {"samples": int(t.size), "fixes_applied": applied}
    if t.size > 0 and _has_columns(args.log, GROUND_TRUTH):
        from odokit.io.logs import read_columns

        gt = np.column_stack(read_columns(args.log, GROUND_TRUTH))  # not a log's time order
        p, c = predicted
        sigma = np.array(GROUND_TRUTH_SIGMA if args.gt_sigma is None else args.gt_sigma)
        # the ground truth has its own error: its covariance adds to the filter's (without
        # it the first samples' near-zero covariance makes the mean NEES meaningless)
        v = nees(gt - p, c + np.diag(sigma**2))  # heading error wrapped
        out |= {
            "nees_mean": float(v.mean()),
            "nees_median": float(np.median(v)),
            "inside_95": float(np.mean(v <= CHI2_3DOF_95)),
            "gt_sigma": sigma.tolist(),
        }
    print(json.dumps(out))
    return 0


def _read(path: str, columns: tuple[str, str, str]) -> tuple[np.ndarray, ...]:
    """Three columns of a CSV log, whole (by :func:`odokit.io.logs.iter_log_chunks`)."""
    import numpy as np

    from odokit.io.logs import LogColumns, iter_log_chunks

    chunks = list(iter_log_chunks(path, LogColumns(*columns)))
    return tuple(np.concatenate([c[j] for c in chunks]) for j in range(3))


def _has_columns(path: str, columns: tuple[str, ...]) -> bool:
    from odokit.io.logs import log_header  # a BOM, gzip, non-UTF-8: as the log reader

    return set(columns) <= set(log_header(path))


def _filter(
    ekf: PoseEKF, t: np.ndarray, left: np.ndarray, right: np.ndarray, fixes: list[Fix]
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray], int]:
    """Filtered poses and covariances at every sample, the predictions before the fixes
    applied there, and the number of fixes applied.

    Each row's ticks are the increments of the cycle ending at its time, as
    ``odokit dead-reckon`` reads them: the counters start at zero one cycle before the
    first row (the second row's cycle length; 1 s for a one-row log; the length only
    affects the twist). A fix between two rows is applied at its own time (the row's arc
    split there, :class:`odokit.core.ekf.PoseEKF`); a fix before the first cycle at the
    start pose."""
    import numpy as np

    from odokit.cli._options import CliError
    from odokit.core.ekf import same_time

    for name, ticks in (("ticks_left", left), ("ticks_right", right)):
        frac = np.flatnonzero(ticks != np.round(ticks))
        if frac.size:
            raise CliError(
                f"odokit filter: expected whole tick counts in `{name}`, got "
                f"{ticks[frac[0]]} in data row {int(frac[0]) + 1}"
            )
    cl = np.cumsum(left).astype(np.int64)
    cr = np.cumsum(right).astype(np.int64)
    poses, covs = np.empty((t.size, 3)), np.empty((t.size, 3, 3))
    pred_poses, pred_covs = np.empty((t.size, 3)), np.empty((t.size, 3, 3))
    t_ref = float(t[0]) - (float(t[1] - t[0]) if t.size > 1 else 1.0)
    k = 0
    while k < len(fixes) and (fixes[k].t <= t_ref or same_time(fixes[k].t, t_ref)):
        ekf.correct(fixes[k])  # before any reading: at the start pose
        k += 1
    ekf.update(t_ref, 0, 0)
    for i in range(t.size):
        ti = float(t[i])
        while k < len(fixes) and fixes[k].t < ti and not same_time(fixes[k].t, ti):
            ekf.correct(fixes[k])  # held, applied inside this row's cycle by update
            k += 1
        ekf.update(ti, int(cl[i]), int(cr[i]))
        pred_poses[i], pred_covs[i] = ekf.pose, ekf.cov
        while k < len(fixes) and (fixes[k].t <= ti or same_time(fixes[k].t, ti)):
            ekf.correct(fixes[k])
            k += 1
        poses[i], covs[i] = ekf.pose, ekf.cov
    return poses, covs, (pred_poses, pred_covs), k

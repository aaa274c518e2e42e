"""``odokit filter``: an EKF over an encoder log with absolute fixes."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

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
        "Writes the filtered trajectory (.csv, .npz, .tum). With --json, prints the "
        "normalized estimation error squared against the ground truth when present.",
        epilog="example:\n  odokit filter log.csv --robot robot.toml --fixes fixes.csv "
        "-o filtered.csv --json",
        parents=[parents.robot_file, parents.output, parents.json],
    )
    p.add_argument("log", help="CSV encoder log")
    p.add_argument("--fixes", required=True, metavar="FIXES", help="CSV of absolute fixes")
    return p


def run(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from odokit.core.ekf import PoseEKF
    from odokit.core.stats import CHI2_3DOF_95, nees
    from odokit.io.fixes import read_fixes
    from odokit.io.robot_file import read_robot
    from odokit.io.trajectories import TrajectoryWriter

    rf = read_robot(args.robot)
    fixes = sorted(read_fixes(args.fixes), key=lambda f: f.t)
    writer = TrajectoryWriter(args.output, force=args.force)
    t, left, right = _read(args.log, ("t", "ticks_left", "ticks_right"))
    ekf = PoseEKF(rf.robot, rf.noise)
    poses, covs, predicted, applied = _filter(ekf, t, left, right, fixes)
    writer.write(t, poses, covs)
    writer.close()
    if not args.json:
        print(f"wrote {t.size} filtered poses to {args.output} ({applied} fixes applied)")
        return 0
    out: dict[str, object] = {"samples": int(t.size), "fixes_applied": applied}
    if t.size > 1 and _has_columns(args.log, GROUND_TRUTH):
        gt = np.column_stack(_read(args.log, GROUND_TRUTH))
        p, c = predicted
        v = nees(gt[1:] - p[1:], c[1:] + 1e-12 * np.eye(3))
        out |= {"nees_mean": float(v.mean()), "inside_95": float(np.mean(v <= CHI2_3DOF_95))}
    print(json.dumps(out))
    return 0


def _read(path: str, columns: tuple[str, str, str]) -> tuple[np.ndarray, ...]:
    """Three columns of a CSV log, whole (by :func:`odokit.io.logs.iter_log_chunks`)."""
    import numpy as np

    from odokit.io.logs import LogColumns, iter_log_chunks

    chunks = list(iter_log_chunks(path, LogColumns(*columns)))
    return tuple(np.concatenate([c[j] for c in chunks]) for j in range(3))


def _has_columns(path: str, columns: tuple[str, ...]) -> bool:
    with open(path, newline="") as fh:
        names = {h.strip() for h in fh.readline().split(",")}
    return set(columns) <= names


def _filter(
    ekf: PoseEKF, t: np.ndarray, left: np.ndarray, right: np.ndarray, fixes: list[Fix]
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray], int]:
    """Filtered poses and covariances at every sample, the predictions before the fixes
    applied there, and the number of fixes applied. Ticks are increments, rounded."""
    import numpy as np

    cl = np.cumsum(np.round(left)).astype(np.int64)
    cr = np.cumsum(np.round(right)).astype(np.int64)
    poses, covs = np.empty((t.size, 3)), np.empty((t.size, 3, 3))
    pred_poses, pred_covs = np.empty((t.size, 3)), np.empty((t.size, 3, 3))
    k = 0
    for i in range(t.size):
        ekf.update(float(t[i]), int(cl[i]), int(cr[i]))
        pred_poses[i], pred_covs[i] = ekf.pose, ekf.cov
        while k < len(fixes) and fixes[k].t <= t[i]:
            ekf.correct(fixes[k])
            k += 1
        poses[i], covs[i] = ekf.pose, ekf.cov
    return poses, covs, (pred_poses, pred_covs), k

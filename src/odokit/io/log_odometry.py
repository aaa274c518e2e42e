"""The flows over an encoder log: dead reckoning and the EKF, chunk by chunk.

:func:`dead_reckon_log` is ``odokit dead-reckon`` and :func:`filter_log` ``odokit
filter``: each reads the log with :func:`odokit.io.logs.read_wheel_log` (every option of
:class:`~odokit.io.logs.LogColumns`, the motion checked) and yields the poses and
covariances (world frame, m and rad, heading accumulated) at its rows, chunk by chunk, each
chunk starting from the pose and covariance the one before ended with: a log of any length
in bounded memory. Write them with :class:`odokit.io.trajectories.TrajectoryWriter`.

The filter's fixes must lie in the log's time span (from the start of its first cycle to
its last row): a fix outside it is a fix in another clock or unit (a log stamped in ns
read as seconds applies every fix in its first cycle), refused after the last chunk
(before an output is complete) unless ``allow_fixes_outside``.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from odokit.core.checks import FloatArray, as_cov, as_pose, overflow_guard
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.ekf import UNKNOWN, Fix, FixCounts, LogFilter, position_unknown
from odokit.core.engine import check_engine, choose_engine
from odokit.core.error_model import RobotNoise
from odokit.core.plausibility import DEFAULT_LIMITS, MotionLimits
from odokit.core.robot import DiffDrive
from odokit.core.stats import GROUND_TRUTH_SIGMA, ground_truth_cov, nees
from odokit.core.systematic_uncertainty import SystematicUncertainty
from odokit.errors import OdokitInputError
from odokit.io.logs import (
    DEFAULT_COLUMNS,
    LogColumns,
    estimate_rows,
    log_header,
    read_columns,
    read_wheel_log,
)

__all__ = [
    "GROUND_TRUTH_COLUMNS",
    "FilteredRows",
    "LogHistory",
    "LogPoses",
    "dead_reckon_history",
    "dead_reckon_log",
    "filter_log",
]

# the ground-truth columns a filtered log may carry beside its wheels (x, y m; theta rad)
GROUND_TRUTH_COLUMNS = ("gt_x", "gt_y", "gt_theta")


class LogPoses(NamedTuple):
    """The poses (n, 3) and covariances (n, 3, 3) after each of a chunk's rows, their times
    ``t`` (n,) s and their numbers in the file (the header is row 1)."""

    t: FloatArray
    poses: FloatArray
    covs: FloatArray
    rows: Sequence[int]


class LogHistory(NamedTuple):
    """A whole log in memory: times ``t`` (N + 1,) s, poses (N + 1, 3) and covariances
    (N + 1, 3, 3), the start first (at the first row's time), then after each row."""

    t: FloatArray
    poses: FloatArray
    covs: FloatArray


class FilteredRows(NamedTuple):
    """The filtered poses (n, 3) and covariances (n, 3, 3) at a chunk's rows, after the
    fixes at each row's time; ``nees`` of the predictions (before those fixes) against the
    log's ground truth, None unless scored (the rows of an unknown start before its first
    fix left out: nothing to score); what became of the fixes so far, ``counts``."""

    t: FloatArray
    poses: FloatArray
    covs: FloatArray
    rows: Sequence[int]
    nees: FloatArray | None
    counts: FixCounts

    @property
    def fixes_applied(self) -> int:
        """The fixes applied so far (``counts.applied``)."""
        return self.counts.applied


def dead_reckon_log(
    path: str | Path,
    robot: DiffDrive,
    noise: RobotNoise = None,
    columns: LogColumns = DEFAULT_COLUMNS,
    *,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    chunk_rows: int = 100_000,
    limits: MotionLimits | None = DEFAULT_LIMITS,
    engine: str | None = None,
    systematic: SystematicUncertainty | None = None,
) -> Iterator[LogPoses]:
    """Dead-reckon a log chunk by chunk (:func:`odokit.core.dead_reckoning.dead_reckon`).

    ``noise``: the robot's error model (WheelNoise, plus SlipNoise when it has one).
    ``systematic``: the uncertainty of its calibrated systematic parameters (the robot
    file's ``[systematic]``): every covariance then includes ``S Sigma_p S^T``, each chunk
    continuing the last one's sensitivity and random covariance (derivation 3 of
    :mod:`odokit.core.systematic_uncertainty`), so the chunks equal one ``dead_reckon``.
    ``engine``: as ``dead_reckon``'s; None chooses it now, by the log's size
    (:func:`odokit.core.engine.choose_engine`). The other parameters are those of
    :func:`~odokit.io.logs.read_wheel_log` and ``dead_reckon``'s start.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from odokit import DiffDrive, WheelNoise
    >>> log = pathlib.Path(tempfile.mkdtemp()) / "log.csv"
    >>> _ = log.write_text("t,ticks_left,ticks_right\\n0.1,100,100\\n0.2,100,120\\n")
    >>> robot = DiffDrive(0.2, 0.084, 0.084, ticks_per_rev=2796.8)
    >>> [p.poses.shape for p in dead_reckon_log(log, robot, WheelNoise(1e-3, 1e-3))]
    [(2, 3)]
    """
    chosen = choose_engine(estimate_rows(path)) if engine is None else engine
    check_engine(chosen)
    if systematic is not None and not isinstance(systematic, SystematicUncertainty):
        raise OdokitInputError(
            "Expected `systematic` to be a SystematicUncertainty or None, got "
            f"{type(systematic).__name__}"
        )
    return _dead_reckon(
        path, robot, noise, columns, (pose0, cov0), chunk_rows, limits, chosen, systematic
    )


def _dead_reckon(
    path: str | Path,
    robot: DiffDrive,
    noise: RobotNoise,
    columns: LogColumns,
    start: tuple[ArrayLike, ArrayLike | None],
    chunk_rows: int,
    limits: MotionLimits | None,
    engine: str,
    systematic: SystematicUncertainty | None,
) -> Iterator[LogPoses]:
    pose, cov = as_pose(start[0]), as_cov(start[1])
    sens = None  # the sensitivity the last chunk ended with (with ``systematic``)
    for c in read_wheel_log(path, robot, columns, chunk_rows=chunk_rows, limits=limits):
        r = dead_reckon(
            c.d_left, c.d_right, robot.wheel_base, pose0=pose, cov0=cov, noise=noise,
            engine=engine, systematic=systematic, sensitivity0=sens,
        )  # fmt: skip
        yield LogPoses(c.t, r.poses[1:], r.covs[1:], c.rows)
        pose, cov = r.pose, r.random_cov
        sens = None if r.sensitivity is None else r.sensitivity[-1]


def dead_reckon_history(
    path: str | Path,
    robot: DiffDrive,
    noise: RobotNoise = None,
    columns: LogColumns = DEFAULT_COLUMNS,
    *,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    limits: MotionLimits | None = DEFAULT_LIMITS,
    systematic: SystematicUncertainty | None = None,
) -> LogHistory:
    """:func:`dead_reckon_log`'s chunks joined, the start first: a log held in memory
    (what ``odokit plot path`` and ``plot covariance`` draw)."""
    chunks = dead_reckon_log(
        path, robot, noise, columns, pose0=pose0, cov0=cov0, limits=limits, systematic=systematic
    )
    parts = list(chunks)
    t = np.concatenate([parts[0].t[:1], *(q.t for q in parts)])
    poses = np.concatenate([as_pose(pose0)[None], *(q.poses for q in parts)])
    covs = np.concatenate([as_cov(cov0)[None], *(q.covs for q in parts)])
    return LogHistory(t, poses, covs)


def filter_log(
    path: str | Path,
    robot: DiffDrive,
    noise: RobotNoise,
    fixes: Sequence[Fix],
    columns: LogColumns = DEFAULT_COLUMNS,
    *,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | str | None = None,
    gate: float | None = None,
    score: bool = False,
    gt_sigma: ArrayLike = GROUND_TRUTH_SIGMA,
    allow_fixes_outside: bool = False,
    chunk_rows: int = 100_000,
    limits: MotionLimits | None = DEFAULT_LIMITS,
    systematic: SystematicUncertainty | None = None,
) -> Iterator[FilteredRows]:
    """The EKF over a log with absolute fixes (:class:`odokit.core.ekf.LogFilter`), chunk by
    chunk.

    Each row's wheel distances are those of the cycle ending at its time: the first cycle
    starts one cycle before the first row (the second row's cycle length; 1 s for a
    one-row log), where the filter starts at ``pose0`` with ``cov0``: None is a known
    start (zero covariance) without fixes and an unknown one (``"unknown"``,
    :data:`odokit.core.ekf.UNKNOWN`: the first fix sets the pose) with fixes; a fix at or
    before the start initialises the filter. A fix between two rows is applied at its own
    time (that row's arc split there); ``gate``: a fix whose normalized innovation squared
    exceeds this chi-square quantile is rejected and counted (None: no gate).

    ``score``: also the NEES of the predictions against the log's ground truth columns
    :data:`GROUND_TRUTH_COLUMNS` when it has them (heading wrapped; the ground truth's own
    error, :func:`~odokit.core.stats.ground_truth_cov` of ``gt_sigma``, added to the
    filter's covariance; the rows of an unknown start before its first fix left out).
    ``allow_fixes_outside``: apply fixes outside the log's time span instead of refusing
    them (module docstring). ``systematic``: the robot's ``[systematic]``, for the consider
    filter (:class:`~odokit.core.ekf.PoseEKF`; ``Sigma_p`` never updated). The rest as
    :func:`~odokit.io.logs.read_wheel_log`.

    Raises
    ------
    OdokitInputError
        Fixes outside the log's time span (after the last chunk), naming both spans; a
        ground truth whose NEES overflows float64, naming its row.
    """
    sigma = np.asarray(gt_sigma, dtype=float)
    s_gt = ground_truth_cov(sigma)  # checked now, before the log is read
    start_cov = UNKNOWN if cov0 is None and len(fixes) else cov0
    gt = None  # the ground truth beside the log, whole columns
    if score and set(GROUND_TRUTH_COLUMNS) <= set(log_header(path)):
        gt = np.column_stack(read_columns(path, GROUND_TRUTH_COLUMNS))
    ekf: LogFilter | None = None
    n, start, end = 0, 0.0, 0.0
    for c in read_wheel_log(path, robot, columns, chunk_rows=chunk_rows, limits=limits):
        t = c.t
        if ekf is None:  # the first cycle: one cycle before the first row
            start = float(t[0]) - (float(t[1] - t[0]) if t.size > 1 else 1.0)
            ekf = LogFilter(
                robot, noise, fixes, start, pose0=pose0, cov0=start_cov, gate=gate,
                systematic=systematic,
            )  # fmt: skip
        poses, covs, p, cv = ekf.run(t, c.d_left, c.d_right)
        v = None if gt is None else _nees(gt[n : n + t.size], p, cv, s_gt, c.rows)
        yield FilteredRows(t, poses, covs, c.rows, v, ekf.counts)
        n += t.size
        end = float(t[-1])
    if fixes and not allow_fixes_outside:
        _check_span(Path(path), fixes, start, end)


def _nees(
    gt: FloatArray, p: FloatArray, c: FloatArray, s_gt: FloatArray, rows: Sequence[int]
) -> FloatArray:
    """The NEES of a chunk's predictions against the ground truth, whose own error adds to
    the filter's covariance (else the first samples' near-zero covariance makes the mean
    NEES meaningless); the rows of an unknown start before its first fix left out."""
    known = ~position_unknown(c)
    with overflow_guard():
        v = nees(gt[known] - p[known], c[known] + s_gt)
    bad = np.flatnonzero(~np.isfinite(v))
    if bad.size:
        row = np.asarray(rows)[known][bad[0]]
        raise OdokitInputError(
            "Expected the ground truth `gt_x`, `gt_y`, `gt_theta` to give a finite NEES "
            f"against the filter, got {v[bad[0]]} at row {int(row)} (an error beyond 1e154 m "
            "overflows float64 when squared)"
        )
    return v


def _check_span(path: Path, fixes: Sequence[Fix], start: float, end: float) -> None:
    lo, hi = min(f.t for f in fixes), max(f.t for f in fixes)
    if lo < start or hi > end:
        outside = sum(1 for f in fixes if not start <= f.t <= end)
        raise OdokitInputError(
            f"{path}: {outside} of {len(fixes)} fixes lie outside the log's time span: the "
            f"fixes span {lo:.9g} to {hi:.9g} s, the log {start:.9g} to {end:.9g} s: times "
            "in another unit or clock? give the log's unit with --time-unit (time_unit=...), "
            "or --allow-fixes-outside (allow_fixes_outside=True) to apply them anyway"
        )

"""The calibration of any drive from files: a robot file, drive logs and their ground truth.

:func:`read_drive_runs` reads what ``odokit calibrate drive`` fits
(:func:`odokit.calibration.drive_fit.fit_logged_runs`): the nominal drive and a starting
noise from a robot file with a ``[drive]`` table (:func:`~odokit.io.drive_file
.read_drive_robot`), each log read by :func:`~odokit.io.drive_logs.read_drive_log`, each
paired with a ground-truth CSV ``t,x,y,theta`` (s, m, rad; what ``odokit example-data
--drive`` writes as ``ground_truth.csv``). A log row ending at time ``t_k`` is the sample
from the row before it (the first row: from ``t_1 - dt_1``, :mod:`odokit.io.drive_logs`);
a ground-truth row at one of those boundaries (within :data:`TIME_TOLERANCE` of a cycle) is
the pose there, the others are not used (no interpolation); at least two must match.

:func:`write_calibrated_drive` writes the fitted drive and noise as a robot file
(atomically, ``force`` replacing only an earlier robot file) with a ``[calibration]``
table: what made it, the inputs, and each parameter's and fitted noise field's estimate
and 95 % interval (:func:`odokit.calibration.drive_fit.calibration_table`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from odokit.core.checks import FloatArray
from odokit.core.drives.base import Drive, DriveNoise
from odokit.errors import DataFormatError, OdokitInputError
from odokit.io._csv import CsvFile
from odokit.io.drive_file import DriveFile, read_drive_robot, write_drive_robot
from odokit.io.drive_logs import DEFAULT_DRIVE_COLUMNS, DriveColumns, read_drive_log

__all__ = [
    "TIME_TOLERANCE",
    "TRUTH_COLUMNS",
    "LoggedRun",
    "read_drive_runs",
    "read_ground_truth",
    "write_calibrated_drive",
]

TRUTH_COLUMNS = ("t", "x", "y", "theta")
TIME_TOLERANCE = 0.01  # of a cycle: a ground-truth time this close to a boundary is its pose


def read_ground_truth(path: str | Path) -> FloatArray:
    """A ground-truth CSV (header naming ``t,x,y,theta``, any order, other columns
    ignored) as an array (M, 4) in the file's order; times must increase strictly."""
    rows = []
    with CsvFile(path) as f:
        f.column_index(TRUTH_COLUMNS, what="expected t,x,y,theta")
        for chunk in f.chunks():
            rows.append(f.numbers(chunk, TRUTH_COLUMNS))
        p = f.path
    data = np.concatenate(rows) if rows else np.zeros((0, 4))
    if data.shape[0] < 2:
        raise DataFormatError(f"{p}: expected at least 2 ground-truth rows, got {data.shape[0]}")
    bad = np.flatnonzero(np.diff(data[:, 0]) <= 0)
    if bad.size:
        raise DataFormatError(
            f"{p}: data row {int(bad[0]) + 2}: time {data[bad[0] + 1, 0]!r} does not increase; "
            "ground-truth times must increase strictly"
        )
    return data


def _boundaries(t: FloatArray, dt: FloatArray) -> FloatArray:
    return np.concatenate(([t[0] - dt[0]], t))


def _matched(
    log: str | Path, truth: str | Path, t: FloatArray, dt: FloatArray
) -> tuple[np.ndarray, FloatArray]:
    """The boundary indices with a ground-truth pose, and those poses (heading unwrapped)."""
    g = read_ground_truth(truth)
    bounds = _boundaries(t, dt)
    cycle = np.concatenate((dt[:1], dt))
    k = np.clip(np.searchsorted(bounds, g[:, 0]), 1, bounds.size - 1)
    near = np.where(np.abs(bounds[k - 1] - g[:, 0]) <= np.abs(bounds[k] - g[:, 0]), k - 1, k)
    ok = np.abs(bounds[near] - g[:, 0]) <= TIME_TOLERANCE * cycle[near]
    if np.count_nonzero(ok) < 2:
        raise OdokitInputError(
            f"{truth}: expected ground-truth times at two or more of the cycles of {log} "
            f"({bounds[0]:.6g} to {bounds[-1]:.6g} s), got {np.count_nonzero(ok)}"
        )
    at, poses = near[ok], g[ok, 1:].copy()
    poses[:, 2] = np.unwrap(poses[:, 2])
    return at, poses


class LoggedRun(NamedTuple):
    """One drive log with its ground truth: the readings (N, R), durations (N,), the
    sample boundaries ``at`` (M,) with a ground-truth pose and those poses ``truth`` (M, 3),
    heading unwrapped (:func:`odokit.calibration.drive_fit.drive_run`'s arguments)."""

    readings: FloatArray
    dt: FloatArray
    at: np.ndarray
    truth: FloatArray


def read_drive_runs(
    robot: str | Path,
    logs: Sequence[str | Path],
    truths: Sequence[str | Path],
    *,
    columns: DriveColumns = DEFAULT_DRIVE_COLUMNS,
) -> tuple[DriveFile, list[LoggedRun]]:
    """The robot file (its ``[noise]`` required: the fit's start) and each of ``logs``
    with the ground truth of the same position in ``truths`` (module docstring)."""
    if isinstance(logs, str | os.PathLike) or not logs:
        raise OdokitInputError(f"Expected `logs` to be one or more drive logs, got {logs!r}")
    if isinstance(truths, str | os.PathLike) or len(truths) != len(logs):
        raise OdokitInputError(
            f"Expected one ground-truth file per log ({len(logs)}), got {truths!r}"
        )
    df = read_drive_robot(robot)
    if df.noise is None:
        raise OdokitInputError(
            f"{robot}: the robot file has no [noise] table: give the fields of the "
            f"{df.kind} drive's noise model as the fit's starting values"
        )
    runs = []
    for log, truth in zip(logs, truths, strict=True):
        chunk = read_drive_log(log, df.drive, columns)
        at, poses = _matched(log, truth, chunk.t, chunk.dt)
        runs.append(LoggedRun(chunk.readings, chunk.dt, at, poses))
    return df, runs


def write_calibrated_drive(
    path: str | Path,
    drive: Drive,
    noise: DriveNoise,
    calibration: Mapping[str, object],
    *,
    inputs: Sequence[str | Path],
    force: bool = False,
) -> Path:
    """The fitted drive and noise as a robot file whose ``[calibration]`` table is
    ``calibration`` (:func:`odokit.calibration.drive_fit.calibration_table`), atomically;
    ``force`` replaces only an earlier robot file."""
    comment = f"by {calibration.get('by', 'odokit')}"
    if calibration.get("conservative"):
        comment += ": the noise fields at the upper ends of their 95 % intervals"
    if calibration.get("noise_fitted") == []:
        comment += "; the noise not fitted, the input's [noise] held"
    return write_drive_robot(
        path, drive, noise, force=force, comment=comment, inputs=inputs, calibration=calibration
    )

"""A small example made from a bundled real run, so that the README's commands run on it.

:func:`write_example` writes, into a new folder:

- ``log.csv``: the run's encoder log, ``t,ticks_left,ticks_right`` (increments; the first
  row is the start, with zero increments), for ``odokit dead-reckon`` and ``filter``;
- ``fixes.csv``: the run's ground truth (OptiTrack) every ``fix_every`` seconds as pose
  fixes of 1 cm and 0.02 rad standard deviation (the measurements as recorded, not
  perturbed), for ``odokit filter --fixes``;
- ``robot.toml``: the robot's nominal geometry from the set's metadata, with wheel noise
  ``k_left = k_right = 2e-3 m^1/2`` (the order ``odokit calibrate noise`` fits on this
  robot: k_right = 2.1e-3);
- ``joint_states/``: a ROS 2 bag (sqlite3, needs the extra ``ros``) of
  ``sensor_msgs/JointState`` with the wheel angles (rad) of ``left_wheel_joint`` and
  ``right_wheel_joint``, stamped ``EPOCH_NS`` + t, for ``odokit ros-odometry``;
- ``odokit-manifest.json``: the SHA-256 of each of these files, by which a later
  ``write_example(..., force=True)`` recognises the folder as its own and replaces it
  (:func:`odokit.io.outputs.is_output_of_kind`, kind ``example-data``): a folder holding
  anything else, or a file changed since, is never replaced.

The run is the first of the first bundled set of 1.7 m squares (OptiOdom, MIT; see
``odokit/data/optiodom``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odokit.core.error_model import WheelNoise
from odokit.io.optiodom import OptiOdomRun, bundled_set_dirs, read_set
from odokit.io.outputs import MANIFEST, atomic_dir, check_output, write_manifest
from odokit.io.robot_file import write_robot

__all__ = ["EPOCH_NS", "FILES", "ExampleFiles", "write_example"]

EPOCH_NS = 1_700_000_000 * 1_000_000_000  # stamps of the bag: a plausible wall-clock epoch
FILES = frozenset({"log.csv", "fixes.csv", "robot.toml", "joint_states", "README.txt", MANIFEST})
NOISE = WheelNoise(2e-3, 2e-3)


@dataclass(frozen=True)
class ExampleFiles:
    directory: Path
    log: Path
    fixes: Path
    robot: Path
    bag: Path | None  # None without rosbags
    run: str
    samples: int


def _log_csv(run: OptiOdomRun) -> str:
    rows = ["t,ticks_left,ticks_right", f"{run.t[0]:.6f},0,0"]
    for t, a, b in zip(run.t[1:], run.ticks_left, run.ticks_right, strict=True):
        rows.append(f"{t:.6f},{int(a)},{int(b)}")
    return "\n".join(rows) + "\n"


def _fixes_csv(run: OptiOdomRun, every: float) -> str:
    rows = ["t,x,y,theta,var_x,var_y,var_theta"]
    next_t = every
    for t, (x, y, th) in zip(run.t, run.gt, strict=True):
        if t >= next_t - 1e-9:
            rows.append(f"{t:.6f},{float(x)!r},{float(y)!r},{float(th)!r},1e-4,1e-4,4e-4")
            next_t += every
    return "\n".join(rows) + "\n"


def _bag(path: Path, run: OptiOdomRun, ticks_per_rev: float) -> Path | None:
    try:
        import rosbags  # noqa: F401
    except ImportError:  # pragma: no cover - depends on the installation
        return None
    from odokit.io.rosbag import JointLog
    from odokit.io.rosbag_write import write_joint_states

    rad = 2 * math.pi / ticks_per_rev
    left = np.concatenate(([0.0], np.cumsum(run.ticks_left))) * rad
    right = np.concatenate(([0.0], np.cumsum(run.ticks_right))) * rad
    ns = EPOCH_NS + np.round(run.t * 1e9).astype(np.int64)
    log = JointLog(ns / 1e9, left, right, ns)
    return write_joint_states(path, log, "left_wheel_joint", "right_wheel_joint")


def write_example(
    directory: str | Path, *, force: bool = False, fix_every: float = 5.0
) -> ExampleFiles:
    """Write the example folder (module docstring); it must not exist (or be empty), or be
    an earlier example folder, unchanged, and ``force`` given."""
    d = check_output(os.fspath(directory), kind="example-data", force=force, name="DIR")
    s = read_set(bundled_set_dirs("square")[0])
    run = s.runs[0]
    robot = s.robot()
    with atomic_dir(d, force=force, kind="example-data") as tmp:
        (tmp / "log.csv").write_text(_log_csv(run))
        (tmp / "fixes.csv").write_text(_fixes_csv(run, fix_every))
        write_robot(tmp / "robot.toml", robot, NOISE, comment=f"OptiOdom {s.set_id}, nominal")
        bag = _bag(tmp / "joint_states", run, robot.ticks_per_rev)
        (tmp / "README.txt").write_text(
            f"odokit example data: OptiOdom set {s.set_id}, run {run.name} "
            f"({run.ticks_left.size} samples, {run.t[-1] - run.t[0]:.1f} s); "
            "see odokit.io.example_data.\n"
        )
        write_manifest(tmp, "example-data")
    return ExampleFiles(
        d,
        d / "log.csv",
        d / "fixes.csv",
        d / "robot.toml",
        None if bag is None else d / "joint_states",
        run.name,
        int(run.ticks_left.size),
    )

"""The calibration study on the bundled real robot (OptiOdom, December 2020 sets).

Calibrate on the 1.7 m UMBmark squares recorded with the nominal parameters (wheel base
0.2 m, wheels 0.084 m); validate on runs *not* used for calibration (the circular and
straight-line/turn sets) by the RMS of their end-point position errors, with the nominal
parameters, UMBmark's and trajectory calibration's; fit the noise constants to the
calibration runs' end-point scatter (groups: set and sense). Used by the tests, the README
figures and the demo report.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odokit.calibration.noise import NoiseFit, fit_noise, group_from_runs
from odokit.calibration.runs import GROUND_TRUTH_SIGMA
from odokit.calibration.trajectory import TrajectoryCalibration, calibrate_trajectory
from odokit.calibration.umbmark import UMBmarkResult, endpoint_errors, umbmark
from odokit.core.robot import DiffDrive
from odokit.io.optiodom import OptiOdomRun, bundled_set_dirs, read_set

__all__ = ["RealRobotStudy", "run_study"]


@dataclass(frozen=True)
class RealRobotStudy:
    nominal: DiffDrive
    umbmark: UMBmarkResult
    trajectory: TrajectoryCalibration
    noise: NoiseFit
    heldout_rms: dict[str, float]  # nominal / umbmark / trajectory, m
    heldout_runs: int
    calibration_runs: int

    def as_dict(self) -> dict[str, object]:
        t, u = self.heldout_rms["trajectory"], self.heldout_rms["umbmark"]
        return {
            "emax_before": self.umbmark.emax_before,
            "emax_after": self.umbmark.emax_after,
            "umbmark": {
                k: v
                for k, v in self.umbmark.as_dict().items()
                if k in ("wheel_base", "left_diameter", "right_diameter")
            },
            "trajectory": {
                k: v
                for k, v in self.trajectory.as_dict().items()
                if k in ("wheel_base", "left_diameter", "right_diameter", "std")
            },
            "noise": self.noise.as_dict(),
            "heldout_rms": self.heldout_rms,
            "heldout_runs": self.heldout_runs,
            "trajectory_vs_umbmark": 1.0 - t / u,
        }


def _rms(runs: list[OptiOdomRun], robot: DiffDrive) -> float:
    e = endpoint_errors(runs, robot)
    return float(np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1))))


def run_study() -> RealRobotStudy:
    sets = [read_set(d) for d in bundled_set_dirs("square")]
    cal = [s for s in sets if s.wheel_base == 0.2 and s.side == 1.7]
    nominal = cal[0].robot()
    cal_runs = [r for s in cal for r in s.runs]
    held = [
        r for k in ("circular", "ivanjko") for d in bundled_set_dirs(k) for r in read_set(d).runs
    ]
    umb = umbmark(cal_runs, nominal, side=1.7)
    traj = calibrate_trajectory(cal_runs, nominal)
    groups = []
    for s in cal:
        for sense in ("cw", "ccw"):
            runs = [r for r in s.runs if r.sense == sense]
            if len(runs) < 2:
                continue
            groups.append(
                group_from_runs(
                    endpoint_errors(runs, traj.robot),
                    [r.wheel_distances(traj.robot) for r in runs],
                    traj.robot.wheel_base,
                )
            )
    noise = fit_noise(groups, gt_sigma=GROUND_TRUTH_SIGMA)
    rms = {
        name: _rms(held, robot)
        for name, robot in (
            ("nominal", nominal),
            ("umbmark", umb.robot),
            ("trajectory", traj.robot),
        )
    }
    return RealRobotStudy(nominal, umb, traj, noise, rms, len(held), len(cal_runs))

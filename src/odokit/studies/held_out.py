"""Calibrate on one recording day, validate on another: the bundled robot's honesty check.

The protocol of ``docs/research/held_out_day/PROTOCOL.md`` (pre-registered), as code:

1. Calibration runs: all bundled December 2020 runs (1.7 m squares, circles, lines and turns
   on the spot), each clock-aligned (:mod:`odokit.calibration.clock`).
2. Geometry: :func:`~odokit.calibration.trajectory.calibrate_trajectory` on them (2 s
   windows).
3. Error model: :func:`~odokit.calibration.error_fit.fit_error_model` with its forward
   selection (wheel noise of eq. 4, then the slip terms the calibration runs justify).
4. Held-out runs: all bundled June 2020 runs of the same robot (0.75 m squares, circles,
   lines, turns), scored by :func:`~odokit.calibration.validation.validate` per kind: end poses
   against the predicted 95 % region, and the EKF with ground-truth fixes.

Beside it, today's two-constant model as the command line fitted it before (trajectory
calibration and the repeated-runs noise fit on the December squares only).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from odokit.calibration.clock import align_run, estimate_clock
from odokit.calibration.error_fit import ErrorModelFit, fit_error_model
from odokit.calibration.runs import RunWithTruth, run_kind
from odokit.calibration.trajectory import TrajectoryCalibration, calibrate_trajectory
from odokit.calibration.validation import Validation, validate
from odokit.core.robot import DiffDrive
from odokit.io.optiodom import bundled_set_dirs, read_set
from odokit.studies.real_robot import RealRobotStudy, run_study

__all__ = ["HeldOutStudy", "Labelled", "calibrate_on", "load_day", "run_held_out"]

CALIBRATION_DAY = "2020-12"
HELD_OUT_DAY = "2020-06"
ISSUE_GT_SIGMA = (1e-3, 1e-3, 2e-3)  # the issue's fixed ground-truth noise, m, m and rad


@dataclass(frozen=True)
class Labelled:
    """Runs with their kinds and groups (set ids)."""

    runs: tuple[RunWithTruth, ...]
    kinds: tuple[str, ...]
    groups: tuple[str, ...]


@dataclass(frozen=True)
class HeldOutStudy:
    """What :func:`run_held_out` computed (see the module docstring)."""

    nominal: DiffDrive
    geometry: TrajectoryCalibration
    fit: ErrorModelFit
    today: RealRobotStudy
    held_out: Validation  # the selected model, its fitted ground-truth noise
    held_out_today: Validation  # today's model, the issue's ground-truth noise

    def as_dict(self) -> dict[str, object]:
        return {
            "geometry": self.geometry.as_dict(),
            "fit": self.fit.as_dict(),
            "held_out": self.held_out.as_dict(),
            "held_out_today": self.held_out_today.as_dict(),
        }


def load_day(day: str, kinds: Sequence[str] | None = None) -> Labelled:
    """The bundled runs of one recording day (``kinds``: set kinds, default all three)."""
    runs, labels, groups = [], [], []
    for kind in kinds or ("square", "circular", "ivanjko"):
        for d in bundled_set_dirs(kind, day):
            st = read_set(d)
            for r in st.runs:
                runs.append(r)
                labels.append(run_kind(st.kind, r))
                groups.append(st.set_id)
    return Labelled(tuple(runs), tuple(labels), tuple(groups))


def calibrate_on(data: Labelled, nominal: DiffDrive) -> tuple[TrajectoryCalibration, ErrorModelFit]:
    """Steps 1-3 of the protocol: align the clocks, fit the geometry, fit the error model."""
    aligned = [align_run(r, estimate_clock(r, nominal)) for r in data.runs]  # nominal: the
    # clock fit frees the heading and distance scales, so the geometry need not be known
    geometry = calibrate_trajectory(aligned, nominal)
    fit = fit_error_model(aligned, geometry.robot, kinds=data.kinds, groups=data.groups)
    return geometry, fit


def run_held_out(
    fix_every: float | None = 10.0, today: RealRobotStudy | None = None
) -> HeldOutStudy:
    """The whole protocol on the bundled data (about a minute on two cores).

    ``today``: :func:`~odokit.studies.real_robot.run_study`'s result if the caller has it
    already (it is computed otherwise)."""
    cal = load_day(CALIBRATION_DAY)
    nominal = read_set(bundled_set_dirs("square", CALIBRATION_DAY)[0]).robot()
    geometry, fit = calibrate_on(cal, nominal)
    robot = geometry.robot
    held = load_day(HELD_OUT_DAY)
    today = run_study() if today is None else today
    clocks = [estimate_clock(r, robot) for r in held.runs]
    pos, head = fit.gt_sigma  # the fitted ground-truth noise: x and y alike
    scores = validate(
        held.runs, held.kinds, held.groups, robot, fit.noise, gt_sigma=(pos, pos, head),
        fix_every=fix_every, start_clock_sd=fit.start_clock[1], clocks=clocks,
    )  # fmt: skip
    scores_today = validate(
        held.runs, held.kinds, held.groups, today.trajectory.robot, today.noise.model,
        gt_sigma=ISSUE_GT_SIGMA, fix_every=fix_every, clocks=clocks,
    )  # fmt: skip
    return HeldOutStudy(nominal, geometry, fit, today, scores, scores_today)

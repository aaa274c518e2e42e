"""Calibration of systematic (UMBmark, trajectory) and random (noise, slip) errors
from runs with ground truth, and the clock alignment of those runs.

Its public face: the names below, re-exported from the modules that define them and
imported on first use (PEP 562).
"""

from __future__ import annotations

# what the lazy table resolves to, for type checkers (``X as X``: an explicit re-export)
TYPE_CHECKING = False
if TYPE_CHECKING:
    from odokit.calibration.between_sets import BetweenSets as BetweenSets
    from odokit.calibration.between_sets import SetEstimate as SetEstimate
    from odokit.calibration.between_sets import between_set_moments as between_set_moments
    from odokit.calibration.between_sets import fit_between_sets as fit_between_sets
    from odokit.calibration.between_sets import predictive_inflation as predictive_inflation
    from odokit.calibration.between_sets import relative_cov as relative_cov
    from odokit.calibration.clock import AlignedRun as AlignedRun
    from odokit.calibration.clock import ClockFit as ClockFit
    from odokit.calibration.clock import align_run as align_run
    from odokit.calibration.clock import estimate_clock as estimate_clock
    from odokit.calibration.cross_validation import CrossValidation as CrossValidation
    from odokit.calibration.cross_validation import KindCV as KindCV
    from odokit.calibration.drive_fit import CoverageStudy as CoverageStudy
    from odokit.calibration.drive_fit import DriveFit as DriveFit
    from odokit.calibration.drive_fit import DriveNoiseFit as DriveNoiseFit
    from odokit.calibration.drive_fit import DriveRun as DriveRun
    from odokit.calibration.drive_fit import DriveSystematicFit as DriveSystematicFit
    from odokit.calibration.drive_fit import coverage_study as coverage_study
    from odokit.calibration.drive_fit import drive_run as drive_run
    from odokit.calibration.drive_fit import fit_drive as fit_drive
    from odokit.calibration.drive_fit import fit_drive_noise as fit_drive_noise
    from odokit.calibration.drive_fit import fit_drive_systematic as fit_drive_systematic
    from odokit.calibration.drive_fit import simulate_runs as simulate_runs
    from odokit.calibration.error_fit import ROBOT_TERMS as ROBOT_TERMS
    from odokit.calibration.error_fit import TERMS as TERMS
    from odokit.calibration.error_fit import ErrorModelFit as ErrorModelFit
    from odokit.calibration.error_fit import SelectionStep as SelectionStep
    from odokit.calibration.error_fit import end_error as end_error
    from odokit.calibration.error_fit import end_prediction as end_prediction
    from odokit.calibration.error_fit import fit_error_model as fit_error_model
    from odokit.calibration.error_fit.identifiability import COMPONENTS as COMPONENTS
    from odokit.calibration.error_fit.identifiability import (
        MAX_RELATIVE_HALF_WIDTH as MAX_RELATIVE_HALF_WIDTH,
    )
    from odokit.calibration.error_fit.identifiability import Identifiability as Identifiability
    from odokit.calibration.error_fit.identifiability import MotionWidth as MotionWidth
    from odokit.calibration.error_fit.identifiability import (
        check_runs_suffice as check_runs_suffice,
    )
    from odokit.calibration.error_fit.identifiability import judge as judge
    from odokit.calibration.error_fit.identifiability import prediction_widths as prediction_widths
    from odokit.calibration.error_fit.identifiability import (
        representative_motions as representative_motions,
    )
    from odokit.calibration.lever_arm import lever_arm_gls as lever_arm_gls
    from odokit.calibration.lever_arm import lever_columns as lever_columns
    from odokit.calibration.motions import MIN_AMOUNT as MIN_AMOUNT
    from odokit.calibration.motions import MIN_RUNS as MIN_RUNS
    from odokit.calibration.motions import MOTIONS as MOTIONS
    from odokit.calibration.motions import PIECE_LENGTH as PIECE_LENGTH
    from odokit.calibration.motions import SPOT_WINDOW as SPOT_WINDOW
    from odokit.calibration.motions import Coverage as Coverage
    from odokit.calibration.motions import MotionContent as MotionContent
    from odokit.calibration.motions import coverage as coverage
    from odokit.calibration.motions import motion_content as motion_content
    from odokit.calibration.noise import NoiseFit as NoiseFit
    from odokit.calibration.noise import NoiseGroup as NoiseGroup
    from odokit.calibration.noise import fit_noise as fit_noise
    from odokit.calibration.noise import group_from_runs as group_from_runs
    from odokit.calibration.robot import RobotCalibration as RobotCalibration
    from odokit.calibration.robot import calibrate_robot as calibrate_robot
    from odokit.calibration.runs import GROUND_TRUTH_SIGMA as GROUND_TRUTH_SIGMA
    from odokit.calibration.runs import START_VELOCITY_SAMPLES as START_VELOCITY_SAMPLES
    from odokit.calibration.runs import RunWithTruth as RunWithTruth
    from odokit.calibration.runs import as_gt_sigma as as_gt_sigma
    from odokit.calibration.runs import check_gt_position as check_gt_position
    from odokit.calibration.runs import check_robot as check_robot
    from odokit.calibration.runs import check_runs as check_runs
    from odokit.calibration.runs import run_kind as run_kind
    from odokit.calibration.runs import start_velocity as start_velocity
    from odokit.calibration.runs import wheel_distances as wheel_distances
    from odokit.calibration.trajectory import GEOMETRY_PARAMETERS as GEOMETRY_PARAMETERS
    from odokit.calibration.trajectory import TrajectoryCalibration as TrajectoryCalibration
    from odokit.calibration.trajectory import calibrate_trajectory as calibrate_trajectory
    from odokit.calibration.trajectory import window_residuals as window_residuals
    from odokit.calibration.umbmark import UMBmarkResult as UMBmarkResult
    from odokit.calibration.umbmark import check_square as check_square
    from odokit.calibration.umbmark import endpoint_errors as endpoint_errors
    from odokit.calibration.umbmark import square_moves as square_moves
    from odokit.calibration.umbmark import umbmark_from_errors as umbmark_from_errors
    from odokit.calibration.validation import KindScore as KindScore
    from odokit.calibration.validation import RunScore as RunScore
    from odokit.calibration.validation import Validation as Validation
    from odokit.calibration.validation import validate as validate

# public name -> the module that defines it (imported on first access)
_LAZY = {
    "BetweenSets": "odokit.calibration.between_sets",
    "SetEstimate": "odokit.calibration.between_sets",
    "between_set_moments": "odokit.calibration.between_sets",
    "fit_between_sets": "odokit.calibration.between_sets",
    "predictive_inflation": "odokit.calibration.between_sets",
    "relative_cov": "odokit.calibration.between_sets",
    "AlignedRun": "odokit.calibration.clock",
    "ClockFit": "odokit.calibration.clock",
    "align_run": "odokit.calibration.clock",
    "estimate_clock": "odokit.calibration.clock",
    "CoverageStudy": "odokit.calibration.drive_fit",
    "DriveFit": "odokit.calibration.drive_fit",
    "DriveNoiseFit": "odokit.calibration.drive_fit",
    "DriveRun": "odokit.calibration.drive_fit",
    "DriveSystematicFit": "odokit.calibration.drive_fit",
    "coverage_study": "odokit.calibration.drive_fit",
    "drive_run": "odokit.calibration.drive_fit",
    "fit_drive": "odokit.calibration.drive_fit",
    "fit_drive_noise": "odokit.calibration.drive_fit",
    "fit_drive_systematic": "odokit.calibration.drive_fit",
    "simulate_runs": "odokit.calibration.drive_fit",
    "ErrorModelFit": "odokit.calibration.error_fit",
    "ROBOT_TERMS": "odokit.calibration.error_fit",
    "SelectionStep": "odokit.calibration.error_fit",
    "TERMS": "odokit.calibration.error_fit",
    "end_error": "odokit.calibration.error_fit",
    "end_prediction": "odokit.calibration.error_fit",
    "fit_error_model": "odokit.calibration.error_fit",
    "COMPONENTS": "odokit.calibration.error_fit.identifiability",
    "Identifiability": "odokit.calibration.error_fit.identifiability",
    "MAX_RELATIVE_HALF_WIDTH": "odokit.calibration.error_fit.identifiability",
    "MotionWidth": "odokit.calibration.error_fit.identifiability",
    "check_runs_suffice": "odokit.calibration.error_fit.identifiability",
    "judge": "odokit.calibration.error_fit.identifiability",
    "prediction_widths": "odokit.calibration.error_fit.identifiability",
    "representative_motions": "odokit.calibration.error_fit.identifiability",
    "lever_arm_gls": "odokit.calibration.lever_arm",
    "lever_columns": "odokit.calibration.lever_arm",
    "Coverage": "odokit.calibration.motions",
    "MIN_AMOUNT": "odokit.calibration.motions",
    "MIN_RUNS": "odokit.calibration.motions",
    "MOTIONS": "odokit.calibration.motions",
    "MotionContent": "odokit.calibration.motions",
    "PIECE_LENGTH": "odokit.calibration.motions",
    "SPOT_WINDOW": "odokit.calibration.motions",
    "coverage": "odokit.calibration.motions",
    "motion_content": "odokit.calibration.motions",
    "NoiseFit": "odokit.calibration.noise",
    "NoiseGroup": "odokit.calibration.noise",
    "fit_noise": "odokit.calibration.noise",
    "group_from_runs": "odokit.calibration.noise",
    "CrossValidation": "odokit.calibration.cross_validation",
    "KindCV": "odokit.calibration.cross_validation",
    "RobotCalibration": "odokit.calibration.robot",
    "calibrate_robot": "odokit.calibration.robot",
    "GROUND_TRUTH_SIGMA": "odokit.calibration.runs",
    "RunWithTruth": "odokit.calibration.runs",
    "START_VELOCITY_SAMPLES": "odokit.calibration.runs",
    "as_gt_sigma": "odokit.calibration.runs",
    "check_gt_position": "odokit.calibration.runs",
    "check_robot": "odokit.calibration.runs",
    "check_runs": "odokit.calibration.runs",
    "run_kind": "odokit.calibration.runs",
    "start_velocity": "odokit.calibration.runs",
    "wheel_distances": "odokit.calibration.runs",
    "GEOMETRY_PARAMETERS": "odokit.calibration.trajectory",
    "TrajectoryCalibration": "odokit.calibration.trajectory",
    "calibrate_trajectory": "odokit.calibration.trajectory",
    "window_residuals": "odokit.calibration.trajectory",
    "UMBmarkResult": "odokit.calibration.umbmark",
    "check_square": "odokit.calibration.umbmark",
    "endpoint_errors": "odokit.calibration.umbmark",
    "square_moves": "odokit.calibration.umbmark",
    "umbmark_from_errors": "odokit.calibration.umbmark",
    "KindScore": "odokit.calibration.validation",
    "RunScore": "odokit.calibration.validation",
    "Validation": "odokit.calibration.validation",
    "validate": "odokit.calibration.validation",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

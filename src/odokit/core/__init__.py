"""The math core: numpy and scipy only; it imports nothing of odokit but itself and
:mod:`odokit.errors` (``tests/test_architecture.py`` checks it).

Its public face: the names below, re-exported from the modules that define them and
imported on first use (PEP 562), so that ``import odokit.core.robot`` does not load scipy.
Kelly's engine keeps its own face, :mod:`odokit.core.kelly`; the input checks used by the
layers above live in :mod:`odokit.core.checks`.
"""

from __future__ import annotations

# what the lazy table resolves to, for type checkers (``X as X``: an explicit re-export)
TYPE_CHECKING = False
if TYPE_CHECKING:
    from odokit.core.banana import Banana as Banana
    from odokit.core.banana import fit_banana as fit_banana
    from odokit.core.chong_kleeman import COV_GROWTH as COV_GROWTH
    from odokit.core.chong_kleeman import WHEEL_INPUTS as WHEEL_INPUTS
    from odokit.core.chong_kleeman import WHEEL_NAMES as WHEEL_NAMES
    from odokit.core.chong_kleeman import PoseCov as PoseCov
    from odokit.core.chong_kleeman import arc_covariance as arc_covariance
    from odokit.core.chong_kleeman import eq25_printed as eq25_printed
    from odokit.core.chong_kleeman import propagate_arc as propagate_arc
    from odokit.core.chong_kleeman import spot_turn_covariance as spot_turn_covariance
    from odokit.core.chong_kleeman import straight_line_covariance as straight_line_covariance
    from odokit.core.chong_kleeman import wheel_variances as wheel_variances
    from odokit.core.classical import classical_jacobians as classical_jacobians
    from odokit.core.classical import classical_predict as classical_predict
    from odokit.core.classical import classical_step as classical_step
    from odokit.core.counters import counter_increments as counter_increments
    from odokit.core.counters import wrap_increment as wrap_increment
    from odokit.core.dead_reckoning import DeadReckoning as DeadReckoning
    from odokit.core.dead_reckoning import dead_reckon as dead_reckon
    from odokit.core.ekf import DEFAULT_GATE as DEFAULT_GATE
    from odokit.core.ekf import UNKNOWN as UNKNOWN
    from odokit.core.ekf import UNKNOWN_HEADING_VARIANCE as UNKNOWN_HEADING_VARIANCE
    from odokit.core.ekf import UNKNOWN_POSITION_VARIANCE as UNKNOWN_POSITION_VARIANCE
    from odokit.core.ekf import FilterRun as FilterRun
    from odokit.core.ekf import Fix as Fix
    from odokit.core.ekf import FixCounts as FixCounts
    from odokit.core.ekf import LogFilter as LogFilter
    from odokit.core.ekf import PoseEKF as PoseEKF
    from odokit.core.ekf import gate_limits as gate_limits
    from odokit.core.ekf import innovation_nis as innovation_nis
    from odokit.core.ekf import position_unknown as position_unknown
    from odokit.core.ekf import run_with_fixes as run_with_fixes
    from odokit.core.ekf import same_time as same_time
    from odokit.core.ekf import unknown_cov as unknown_cov
    from odokit.core.engine import (
        ENGINES as ENGINES,
    )
    from odokit.core.error_model import DensitySource as DensitySource
    from odokit.core.error_model import ErrorModel as ErrorModel
    from odokit.core.error_model import ErrorSource as ErrorSource
    from odokit.core.error_model import RobotNoise as RobotNoise
    from odokit.core.error_model import SlipNoise as SlipNoise
    from odokit.core.error_model import WheelNoise as WheelNoise
    from odokit.core.error_model import as_error_model as as_error_model
    from odokit.core.error_model import robot_noise as robot_noise
    from odokit.core.error_model import wheel_model as wheel_model
    from odokit.core.exact import ExactMoments as ExactMoments
    from odokit.core.exact import exact_moments as exact_moments
    from odokit.core.kinematics import MAX_HEADING as MAX_HEADING
    from odokit.core.kinematics import arc_input_jacobians as arc_input_jacobians
    from odokit.core.kinematics import arc_jacobians as arc_jacobians
    from odokit.core.kinematics import arc_step as arc_step
    from odokit.core.kinematics import arc_wheel_jacobians as arc_wheel_jacobians
    from odokit.core.kinematics import integrate as integrate
    from odokit.core.kinematics import transport as transport
    from odokit.core.kinematics import wheel_increments as wheel_increments
    from odokit.core.montecarlo import SimulationResult as SimulationResult
    from odokit.core.montecarlo import simulate as simulate
    from odokit.core.online import OdometryEstimator as OdometryEstimator
    from odokit.core.online import twist as twist
    from odokit.core.plausibility import DEFAULT_LIMITS as DEFAULT_LIMITS
    from odokit.core.plausibility import INTERVALS as INTERVALS
    from odokit.core.plausibility import MAX_WHEEL_BASE as MAX_WHEEL_BASE
    from odokit.core.plausibility import MAX_WHEEL_DIAMETER as MAX_WHEEL_DIAMETER
    from odokit.core.plausibility import MotionLimits as MotionLimits
    from odokit.core.plausibility import MotionState as MotionState
    from odokit.core.plausibility import check_geometry as check_geometry
    from odokit.core.plausibility import check_motion as check_motion
    from odokit.core.relative import between_factor_covariance as between_factor_covariance
    from odokit.core.relative import body_to_world_covariance as body_to_world_covariance
    from odokit.core.relative import compose as compose
    from odokit.core.relative import compose_covariance as compose_covariance
    from odokit.core.relative import relative_covariance as relative_covariance
    from odokit.core.relative import relative_pose as relative_pose
    from odokit.core.relative import rotate_covariance as rotate_covariance
    from odokit.core.robot import (
        DiffDrive as DiffDrive,
    )
    from odokit.core.sizing import SizingResult as SizingResult
    from odokit.core.sizing import ellipse_95_semi_major as ellipse_95_semi_major
    from odokit.core.sizing import required_scale as required_scale
    from odokit.core.stats import CHI2_1DOF_95 as CHI2_1DOF_95
    from odokit.core.stats import CHI2_2DOF_95 as CHI2_2DOF_95
    from odokit.core.stats import CHI2_3DOF_95 as CHI2_3DOF_95
    from odokit.core.stats import GROUND_TRUTH_SIGMA as GROUND_TRUTH_SIGMA
    from odokit.core.stats import chi2_quantile as chi2_quantile
    from odokit.core.stats import correlation as correlation
    from odokit.core.stats import ground_truth_cov as ground_truth_cov
    from odokit.core.stats import nees as nees
    from odokit.core.stats import nees_summary as nees_summary
    from odokit.core.stats import standard_deviations as standard_deviations
    from odokit.core.stats import wrap_angle as wrap_angle
    from odokit.core.systematic import PARAMETERS as PARAMETERS
    from odokit.core.systematic import SystematicErrors as SystematicErrors
    from odokit.core.systematic import pose_error as pose_error
    from odokit.core.systematic import sensitivities as sensitivities
    from odokit.core.systematic_uncertainty import UNCERTAIN_PARAMETERS as UNCERTAIN_PARAMETERS
    from odokit.core.systematic_uncertainty import SystematicUncertainty as SystematicUncertainty
    from odokit.core.systematic_uncertainty import consider_update as consider_update
    from odokit.core.systematic_uncertainty import continue_sensitivity as continue_sensitivity
    from odokit.core.systematic_uncertainty import pose_sensitivity as pose_sensitivity
    from odokit.core.systematic_uncertainty import systematic_covariance as systematic_covariance
    from odokit.core.trajectory import (
        Trajectory as Trajectory,
    )

# public name -> the module that defines it (imported on first access)
_LAZY = {
    "Banana": "odokit.core.banana",
    "fit_banana": "odokit.core.banana",
    "COV_GROWTH": "odokit.core.chong_kleeman",
    "PoseCov": "odokit.core.chong_kleeman",
    "WHEEL_INPUTS": "odokit.core.chong_kleeman",
    "WHEEL_NAMES": "odokit.core.chong_kleeman",
    "arc_covariance": "odokit.core.chong_kleeman",
    "eq25_printed": "odokit.core.chong_kleeman",
    "propagate_arc": "odokit.core.chong_kleeman",
    "spot_turn_covariance": "odokit.core.chong_kleeman",
    "straight_line_covariance": "odokit.core.chong_kleeman",
    "wheel_variances": "odokit.core.chong_kleeman",
    "classical_jacobians": "odokit.core.classical",
    "classical_predict": "odokit.core.classical",
    "classical_step": "odokit.core.classical",
    "counter_increments": "odokit.core.counters",
    "wrap_increment": "odokit.core.counters",
    "DeadReckoning": "odokit.core.dead_reckoning",
    "dead_reckon": "odokit.core.dead_reckoning",
    "DEFAULT_GATE": "odokit.core.ekf",
    "FilterRun": "odokit.core.ekf",
    "Fix": "odokit.core.ekf",
    "FixCounts": "odokit.core.ekf",
    "LogFilter": "odokit.core.ekf",
    "PoseEKF": "odokit.core.ekf",
    "UNKNOWN": "odokit.core.ekf",
    "UNKNOWN_HEADING_VARIANCE": "odokit.core.ekf",
    "UNKNOWN_POSITION_VARIANCE": "odokit.core.ekf",
    "gate_limits": "odokit.core.ekf",
    "innovation_nis": "odokit.core.ekf",
    "position_unknown": "odokit.core.ekf",
    "run_with_fixes": "odokit.core.ekf",
    "same_time": "odokit.core.ekf",
    "unknown_cov": "odokit.core.ekf",
    "ENGINES": "odokit.core.engine",
    "DensitySource": "odokit.core.error_model",
    "ErrorModel": "odokit.core.error_model",
    "ErrorSource": "odokit.core.error_model",
    "RobotNoise": "odokit.core.error_model",
    "SlipNoise": "odokit.core.error_model",
    "WheelNoise": "odokit.core.error_model",
    "as_error_model": "odokit.core.error_model",
    "robot_noise": "odokit.core.error_model",
    "wheel_model": "odokit.core.error_model",
    "ExactMoments": "odokit.core.exact",
    "exact_moments": "odokit.core.exact",
    "MAX_HEADING": "odokit.core.kinematics",
    "arc_input_jacobians": "odokit.core.kinematics",
    "arc_jacobians": "odokit.core.kinematics",
    "arc_step": "odokit.core.kinematics",
    "arc_wheel_jacobians": "odokit.core.kinematics",
    "integrate": "odokit.core.kinematics",
    "transport": "odokit.core.kinematics",
    "wheel_increments": "odokit.core.kinematics",
    "SimulationResult": "odokit.core.montecarlo",
    "simulate": "odokit.core.montecarlo",
    "OdometryEstimator": "odokit.core.online",
    "twist": "odokit.core.online",
    "DEFAULT_LIMITS": "odokit.core.plausibility",
    "INTERVALS": "odokit.core.plausibility",
    "MAX_WHEEL_BASE": "odokit.core.plausibility",
    "MAX_WHEEL_DIAMETER": "odokit.core.plausibility",
    "MotionLimits": "odokit.core.plausibility",
    "MotionState": "odokit.core.plausibility",
    "check_geometry": "odokit.core.plausibility",
    "check_motion": "odokit.core.plausibility",
    "between_factor_covariance": "odokit.core.relative",
    "body_to_world_covariance": "odokit.core.relative",
    "compose": "odokit.core.relative",
    "compose_covariance": "odokit.core.relative",
    "relative_covariance": "odokit.core.relative",
    "relative_pose": "odokit.core.relative",
    "rotate_covariance": "odokit.core.relative",
    "DiffDrive": "odokit.core.robot",
    "SizingResult": "odokit.core.sizing",
    "ellipse_95_semi_major": "odokit.core.sizing",
    "required_scale": "odokit.core.sizing",
    "CHI2_1DOF_95": "odokit.core.stats",
    "CHI2_2DOF_95": "odokit.core.stats",
    "CHI2_3DOF_95": "odokit.core.stats",
    "GROUND_TRUTH_SIGMA": "odokit.core.stats",
    "chi2_quantile": "odokit.core.stats",
    "correlation": "odokit.core.stats",
    "ground_truth_cov": "odokit.core.stats",
    "nees": "odokit.core.stats",
    "nees_summary": "odokit.core.stats",
    "standard_deviations": "odokit.core.stats",
    "wrap_angle": "odokit.core.stats",
    "PARAMETERS": "odokit.core.systematic",
    "SystematicErrors": "odokit.core.systematic",
    "pose_error": "odokit.core.systematic",
    "sensitivities": "odokit.core.systematic",
    "SystematicUncertainty": "odokit.core.systematic_uncertainty",
    "UNCERTAIN_PARAMETERS": "odokit.core.systematic_uncertainty",
    "consider_update": "odokit.core.systematic_uncertainty",
    "continue_sensitivity": "odokit.core.systematic_uncertainty",
    "pose_sensitivity": "odokit.core.systematic_uncertainty",
    "systematic_covariance": "odokit.core.systematic_uncertainty",
    "Trajectory": "odokit.core.trajectory",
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

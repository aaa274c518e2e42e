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
    from odokit.core.banana import (
        Banana as Banana,
        fit_banana as fit_banana,
    )
    from odokit.core.chong_kleeman import (
        COV_GROWTH as COV_GROWTH,
        PoseCov as PoseCov,
        WHEEL_INPUTS as WHEEL_INPUTS,
        WHEEL_NAMES as WHEEL_NAMES,
        arc_covariance as arc_covariance,
        eq25_printed as eq25_printed,
        propagate_arc as propagate_arc,
        spot_turn_covariance as spot_turn_covariance,
        straight_line_covariance as straight_line_covariance,
        wheel_variances as wheel_variances,
    )
    from odokit.core.classical import (
        classical_jacobians as classical_jacobians,
        classical_predict as classical_predict,
        classical_step as classical_step,
    )
    from odokit.core.counters import (
        counter_increments as counter_increments,
        wrap_increment as wrap_increment,
    )
    from odokit.core.dead_reckoning import (
        DeadReckoning as DeadReckoning,
        dead_reckon as dead_reckon,
    )
    from odokit.core.ekf import (
        DEFAULT_GATE as DEFAULT_GATE,
        FilterRun as FilterRun,
        Fix as Fix,
        FixCounts as FixCounts,
        LogFilter as LogFilter,
        PoseEKF as PoseEKF,
        UNKNOWN as UNKNOWN,
        UNKNOWN_HEADING_VARIANCE as UNKNOWN_HEADING_VARIANCE,
        UNKNOWN_POSITION_VARIANCE as UNKNOWN_POSITION_VARIANCE,
        gate_limits as gate_limits,
        innovation_nis as innovation_nis,
        position_unknown as position_unknown,
        run_with_fixes as run_with_fixes,
        same_time as same_time,
        unknown_cov as unknown_cov,
    )
    from odokit.core.engine import (
        ENGINES as ENGINES,
    )
    from odokit.core.error_model import (
        DensitySource as DensitySource,
        ErrorModel as ErrorModel,
        ErrorSource as ErrorSource,
        SlipNoise as SlipNoise,
        WheelNoise as WheelNoise,
        as_error_model as as_error_model,
        robot_noise as robot_noise,
        wheel_model as wheel_model,
    )
    from odokit.core.exact import (
        ExactMoments as ExactMoments,
        exact_moments as exact_moments,
    )
    from odokit.core.kinematics import (
        MAX_HEADING as MAX_HEADING,
        arc_input_jacobians as arc_input_jacobians,
        arc_jacobians as arc_jacobians,
        arc_step as arc_step,
        arc_wheel_jacobians as arc_wheel_jacobians,
        integrate as integrate,
        transport as transport,
        wheel_increments as wheel_increments,
    )
    from odokit.core.montecarlo import (
        SimulationResult as SimulationResult,
        simulate as simulate,
    )
    from odokit.core.online import (
        OdometryEstimator as OdometryEstimator,
        twist as twist,
    )
    from odokit.core.relative import (
        between_factor_covariance as between_factor_covariance,
        body_to_world_covariance as body_to_world_covariance,
        compose as compose,
        compose_covariance as compose_covariance,
        relative_covariance as relative_covariance,
        relative_pose as relative_pose,
        rotate_covariance as rotate_covariance,
    )
    from odokit.core.robot import (
        DiffDrive as DiffDrive,
    )
    from odokit.core.sizing import (
        SizingResult as SizingResult,
        ellipse_95_semi_major as ellipse_95_semi_major,
        required_scale as required_scale,
    )
    from odokit.core.stats import (
        CHI2_1DOF_95 as CHI2_1DOF_95,
        CHI2_2DOF_95 as CHI2_2DOF_95,
        CHI2_3DOF_95 as CHI2_3DOF_95,
        chi2_quantile as chi2_quantile,
        nees as nees,
        wrap_angle as wrap_angle,
    )
    from odokit.core.systematic import (
        PARAMETERS as PARAMETERS,
        SystematicErrors as SystematicErrors,
        pose_error as pose_error,
        sensitivities as sensitivities,
    )
    from odokit.core.systematic_uncertainty import (
        SystematicUncertainty as SystematicUncertainty,
        UNCERTAIN_PARAMETERS as UNCERTAIN_PARAMETERS,
        consider_update as consider_update,
        continue_sensitivity as continue_sensitivity,
        pose_sensitivity as pose_sensitivity,
        systematic_covariance as systematic_covariance,
    )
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
    "chi2_quantile": "odokit.core.stats",
    "nees": "odokit.core.stats",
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

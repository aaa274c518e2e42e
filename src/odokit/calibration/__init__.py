"""Calibration of systematic (UMBmark, trajectory) and random (noise, slip) errors
from runs with ground truth, and the clock alignment of those runs.

Its public face: the names below, re-exported from the modules that define them and
imported on first use (PEP 562).
"""

from __future__ import annotations

# what the lazy table resolves to, for type checkers (``X as X``: an explicit re-export)
TYPE_CHECKING = False
if TYPE_CHECKING:
    from odokit.calibration.between_sets import (
        BetweenSets as BetweenSets,
        SetEstimate as SetEstimate,
        between_set_moments as between_set_moments,
        fit_between_sets as fit_between_sets,
        predictive_inflation as predictive_inflation,
    )
    from odokit.calibration.clock import (
        AlignedRun as AlignedRun,
        ClockFit as ClockFit,
        align_run as align_run,
        estimate_clock as estimate_clock,
    )
    from odokit.calibration.error_fit import (
        ErrorModelFit as ErrorModelFit,
        SelectionStep as SelectionStep,
        TERMS as TERMS,
        end_error as end_error,
        end_prediction as end_prediction,
        fit_error_model as fit_error_model,
    )
    from odokit.calibration.noise import (
        NoiseFit as NoiseFit,
        NoiseGroup as NoiseGroup,
        fit_noise as fit_noise,
        group_from_runs as group_from_runs,
    )
    from odokit.calibration.runs import (
        GROUND_TRUTH_SIGMA as GROUND_TRUTH_SIGMA,
        RunWithTruth as RunWithTruth,
        as_gt_sigma as as_gt_sigma,
        check_robot as check_robot,
        check_runs as check_runs,
        wheel_distances as wheel_distances,
    )
    from odokit.calibration.trajectory import (
        GEOMETRY_PARAMETERS as GEOMETRY_PARAMETERS,
        TrajectoryCalibration as TrajectoryCalibration,
        calibrate_trajectory as calibrate_trajectory,
        window_residuals as window_residuals,
    )
    from odokit.calibration.umbmark import (
        UMBmarkResult as UMBmarkResult,
        check_square as check_square,
        endpoint_errors as endpoint_errors,
        square_moves as square_moves,
        umbmark as umbmark,
        umbmark_from_errors as umbmark_from_errors,
    )

# public name -> the module that defines it (imported on first access)
_LAZY = {
    "BetweenSets": "odokit.calibration.between_sets",
    "SetEstimate": "odokit.calibration.between_sets",
    "between_set_moments": "odokit.calibration.between_sets",
    "fit_between_sets": "odokit.calibration.between_sets",
    "predictive_inflation": "odokit.calibration.between_sets",
    "AlignedRun": "odokit.calibration.clock",
    "ClockFit": "odokit.calibration.clock",
    "align_run": "odokit.calibration.clock",
    "estimate_clock": "odokit.calibration.clock",
    "ErrorModelFit": "odokit.calibration.error_fit",
    "SelectionStep": "odokit.calibration.error_fit",
    "TERMS": "odokit.calibration.error_fit",
    "end_error": "odokit.calibration.error_fit",
    "end_prediction": "odokit.calibration.error_fit",
    "fit_error_model": "odokit.calibration.error_fit",
    "NoiseFit": "odokit.calibration.noise",
    "NoiseGroup": "odokit.calibration.noise",
    "fit_noise": "odokit.calibration.noise",
    "group_from_runs": "odokit.calibration.noise",
    "GROUND_TRUTH_SIGMA": "odokit.calibration.runs",
    "RunWithTruth": "odokit.calibration.runs",
    "as_gt_sigma": "odokit.calibration.runs",
    "check_robot": "odokit.calibration.runs",
    "check_runs": "odokit.calibration.runs",
    "wheel_distances": "odokit.calibration.runs",
    "GEOMETRY_PARAMETERS": "odokit.calibration.trajectory",
    "TrajectoryCalibration": "odokit.calibration.trajectory",
    "calibrate_trajectory": "odokit.calibration.trajectory",
    "window_residuals": "odokit.calibration.trajectory",
    "UMBmarkResult": "odokit.calibration.umbmark",
    "check_square": "odokit.calibration.umbmark",
    "endpoint_errors": "odokit.calibration.umbmark",
    "square_moves": "odokit.calibration.umbmark",
    "umbmark": "odokit.calibration.umbmark",
    "umbmark_from_errors": "odokit.calibration.umbmark",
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

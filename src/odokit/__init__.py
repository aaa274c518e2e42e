"""odokit: wheeled-robot odometry and its errors.

Exact dead reckoning from wheel encoders, the first-order covariance of the pose
(Chong & Kleeman 1997; Kelly 2002), the exact moments beyond first order, Monte Carlo,
calibration, and the online estimator and filter. Conventions are stated once in
:mod:`odokit.core.robot`.

Layers, each importing only those below it: :mod:`odokit.core` (the math, numpy and scipy
only), :mod:`odokit.calibration`, :mod:`odokit.io` and :mod:`odokit.plot`,
:mod:`odokit.studies`, :mod:`odokit.cli`.

The public names below are imported on first use (:data:`_LAZY`, PEP 562), so that
``import odokit`` and ``odokit --help`` do not import numpy; ``dir(odokit)`` and
``__all__`` list them all the same.
"""

from __future__ import annotations

from odokit.errors import OdokitInputError

# not ``from typing import TYPE_CHECKING``: importing typing (with re, contextlib, ...) is
# a quarter of ``odokit --help``; type checkers read any ``TYPE_CHECKING`` as true
TYPE_CHECKING = False
if TYPE_CHECKING:  # what the lazy table resolves to, for type checkers
    from odokit.core.chong_kleeman import (
        PoseCov,
        arc_covariance,
        propagate_arc,
        spot_turn_covariance,
        straight_line_covariance,
    )
    from odokit.core.classical import classical_predict, classical_step
    from odokit.core.dead_reckoning import DeadReckoning, dead_reckon
    from odokit.core.ekf import Fix, PoseEKF, run_with_fixes
    from odokit.core.error_model import ErrorModel, SlipNoise, WheelNoise
    from odokit.core.exact import ExactMoments, exact_moments
    from odokit.core.kinematics import arc_jacobians, arc_step, integrate
    from odokit.core.montecarlo import SimulationResult, simulate
    from odokit.core.online import OdometryEstimator
    from odokit.core.robot import DiffDrive
    from odokit.core.trajectory import Trajectory

__version__ = "0.2.0"

__all__ = [
    "DeadReckoning",
    "DiffDrive",
    "ErrorModel",
    "ExactMoments",
    "Fix",
    "OdokitInputError",
    "OdometryEstimator",
    "PoseCov",
    "PoseEKF",
    "SimulationResult",
    "SlipNoise",
    "Trajectory",
    "WheelNoise",
    "__version__",
    "arc_covariance",
    "arc_jacobians",
    "arc_step",
    "classical_predict",
    "classical_step",
    "dead_reckon",
    "exact_moments",
    "integrate",
    "propagate_arc",
    "run_with_fixes",
    "simulate",
    "spot_turn_covariance",
    "straight_line_covariance",
]

# public name -> the module that defines it (imported on first access)
_LAZY = {
    "PoseCov": "odokit.core.chong_kleeman",
    "arc_covariance": "odokit.core.chong_kleeman",
    "propagate_arc": "odokit.core.chong_kleeman",
    "spot_turn_covariance": "odokit.core.chong_kleeman",
    "straight_line_covariance": "odokit.core.chong_kleeman",
    "classical_predict": "odokit.core.classical",
    "classical_step": "odokit.core.classical",
    "DeadReckoning": "odokit.core.dead_reckoning",
    "dead_reckon": "odokit.core.dead_reckoning",
    "Fix": "odokit.core.ekf",
    "PoseEKF": "odokit.core.ekf",
    "run_with_fixes": "odokit.core.ekf",
    "ErrorModel": "odokit.core.error_model",
    "SlipNoise": "odokit.core.error_model",
    "WheelNoise": "odokit.core.error_model",
    "ExactMoments": "odokit.core.exact",
    "exact_moments": "odokit.core.exact",
    "arc_jacobians": "odokit.core.kinematics",
    "arc_step": "odokit.core.kinematics",
    "integrate": "odokit.core.kinematics",
    "SimulationResult": "odokit.core.montecarlo",
    "simulate": "odokit.core.montecarlo",
    "OdometryEstimator": "odokit.core.online",
    "DiffDrive": "odokit.core.robot",
    "Trajectory": "odokit.core.trajectory",
}

# 0.1's odokit.propagate (one arc) is propagate_arc; kelly.propagate runs a whole log.
_MOVED = {"propagate": "odokit.core.chong_kleeman:propagate_arc"}


def __getattr__(name: str) -> object:
    module = _LAZY.get(name)
    if module is None:  # the old names (with their warning), else AttributeError
        from odokit._deprecated import forward  # imported here: importlib, warnings

        return forward(__name__, _MOVED)(name)
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

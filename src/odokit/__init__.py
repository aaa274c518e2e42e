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

from odokit.errors import CounterError as CounterError
from odokit.errors import DataFormatError as DataFormatError
from odokit.errors import FixesFormatError as FixesFormatError
from odokit.errors import ImplausibleInputError as ImplausibleInputError
from odokit.errors import OdokitError as OdokitError
from odokit.errors import OdokitInputError as OdokitInputError
from odokit.errors import OutputError as OutputError
from odokit.errors import SimulationError as SimulationError
from odokit.errors import TooFewSetsError as TooFewSetsError
from odokit.errors import UndeterminedError as UndeterminedError

# not ``from typing import TYPE_CHECKING``: importing typing (with re, contextlib, ...) is
# a quarter of ``odokit --help``; type checkers read any ``TYPE_CHECKING`` as true
TYPE_CHECKING = False
if TYPE_CHECKING:  # what the lazy table resolves to, for type checkers
    from odokit.core.chong_kleeman import PoseCov as PoseCov
    from odokit.core.chong_kleeman import arc_covariance as arc_covariance
    from odokit.core.chong_kleeman import propagate_arc as propagate_arc
    from odokit.core.chong_kleeman import spot_turn_covariance as spot_turn_covariance
    from odokit.core.chong_kleeman import straight_line_covariance as straight_line_covariance
    from odokit.core.classical import classical_predict as classical_predict
    from odokit.core.classical import classical_step as classical_step
    from odokit.core.dead_reckoning import DeadReckoning as DeadReckoning
    from odokit.core.dead_reckoning import dead_reckon as dead_reckon
    from odokit.core.ekf import Fix as Fix
    from odokit.core.ekf import PoseEKF as PoseEKF
    from odokit.core.ekf import run_with_fixes as run_with_fixes
    from odokit.core.error_model import ErrorModel as ErrorModel
    from odokit.core.error_model import SlipNoise as SlipNoise
    from odokit.core.error_model import WheelNoise as WheelNoise
    from odokit.core.exact import ExactMoments as ExactMoments
    from odokit.core.exact import exact_moments as exact_moments
    from odokit.core.kinematics import arc_jacobians as arc_jacobians
    from odokit.core.kinematics import arc_step as arc_step
    from odokit.core.kinematics import integrate as integrate
    from odokit.core.montecarlo import SimulationResult as SimulationResult
    from odokit.core.montecarlo import simulate as simulate
    from odokit.core.online import OdometryEstimator as OdometryEstimator
    from odokit.core.robot import DiffDrive as DiffDrive
    from odokit.core.trajectory import Trajectory as Trajectory


__version__ = "0.2.0"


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

_ERRORS = [
    "CounterError",
    "DataFormatError",
    "FixesFormatError",
    "ImplausibleInputError",
    "OdokitError",
    "OdokitInputError",
    "OutputError",
    "SimulationError",
    "TooFewSetsError",
    "UndeterminedError",
]
__all__ = sorted([*_LAZY, *_ERRORS, "__version__"])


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

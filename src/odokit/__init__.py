"""odokit: wheeled-robot odometry and its errors.

Exact dead reckoning from wheel encoders, the first-order covariance of the pose
(Chong & Kleeman 1997; Kelly 2002), the exact moments beyond first order, Monte Carlo,
calibration, and the online estimator and filter. Conventions are stated once in
:mod:`odokit.core.robot`.

Layers, each importing only those below it: :mod:`odokit.core` (the math, numpy and scipy
only), :mod:`odokit.calibration`, :mod:`odokit.io` and :mod:`odokit.plot`,
:mod:`odokit.studies`, :mod:`odokit.cli`.
"""

from odokit._deprecated import forward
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
from odokit.core.error_model import ErrorModel, WheelNoise
from odokit.core.exact import ExactMoments, exact_moments
from odokit.core.kinematics import arc_jacobians, arc_step, integrate
from odokit.core.montecarlo import SimulationResult, simulate
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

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

# 0.1's odokit.propagate (one arc) is propagate_arc; kelly.propagate runs a whole log.
__getattr__ = forward(__name__, {"propagate": "odokit.core.chong_kleeman:propagate_arc"})

"""odokit: wheeled-robot odometry and its errors.

Exact dead reckoning from wheel encoders, the first-order covariance of the pose
(Chong & Kleeman 1997; Kelly 2002), and the classical model it replaces. Conventions are
stated once in :mod:`odokit.robot`.
"""

from odokit.covariance.chong_kleeman import (
    arc_covariance,
    propagate,
    spot_turn_covariance,
    straight_line_covariance,
)
from odokit.covariance.classical import classical_predict, classical_step
from odokit.dead_reckoning import DeadReckoning, dead_reckon
from odokit.errors import OdokitInputError
from odokit.kinematics import arc_jacobians, arc_step, integrate
from odokit.robot import DiffDrive, WheelNoise

__version__ = "0.1.0"

__all__ = [
    "DeadReckoning",
    "DiffDrive",
    "OdokitInputError",
    "WheelNoise",
    "__version__",
    "arc_covariance",
    "arc_jacobians",
    "arc_step",
    "classical_predict",
    "classical_step",
    "dead_reckon",
    "integrate",
    "propagate",
    "spot_turn_covariance",
    "straight_line_covariance",
]

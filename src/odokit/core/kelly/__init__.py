"""Kelly's general linearized error propagation (Kelly 2002): trajectories, error sources,
the engine (:mod:`~odokit.core.kelly.propagation`) and section 5's closed forms
(:mod:`~odokit.core.kelly.closed_form`). Conventions in :mod:`odokit.core.kelly.propagation`.
"""

from odokit.core.error_model import ErrorModel, ErrorSource, WheelNoise
from odokit.core.kelly.propagation import (
    initial_response,
    input_response,
    input_transition_matrix,
    propagate,
    propagate_direct,
    transition_matrix,
)
from odokit.core.kelly.sources import (
    CorrelatedEncoderGyro,
    EncoderNoise,
    GyroNoise,
    InputDensity,
    Quantization,
)
from odokit.core.trajectory import Trajectory

__all__ = [
    "CorrelatedEncoderGyro",
    "EncoderNoise",
    "ErrorModel",
    "ErrorSource",
    "GyroNoise",
    "InputDensity",
    "Quantization",
    "Trajectory",
    "WheelNoise",
    "initial_response",
    "input_response",
    "input_transition_matrix",
    "propagate",
    "propagate_direct",
    "transition_matrix",
]

"""Deprecated old path ``odokit.covariance.kelly`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "CorrelatedEncoderGyro": "odokit.core.kelly.sources",
        "EncoderNoise": "odokit.core.kelly.sources",
        "ErrorModel": "odokit.core.error_model",
        "ErrorSource": "odokit.core.error_model",
        "GyroNoise": "odokit.core.kelly.sources",
        "InputDensity": "odokit.core.kelly.sources",
        "Quantization": "odokit.core.kelly.sources",
        "Trajectory": "odokit.core.trajectory",
        "initial_response": "odokit.core.kelly.propagation",
        "input_response": "odokit.core.kelly.propagation",
        "input_transition_matrix": "odokit.core.kelly.propagation",
        "propagate": "odokit.core.kelly.propagation",
        "propagate_direct": "odokit.core.kelly.propagation",
        "transition_matrix": "odokit.core.kelly.propagation",
        "WheelRandomWalk": "odokit.core.error_model:WheelNoise",
    },
)

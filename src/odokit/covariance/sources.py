"""Deprecated old path ``odokit.covariance.sources`` (see :mod:`odokit._deprecated`)."""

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
        "WheelRandomWalk": "odokit.core.error_model:WheelNoise",
    },
)

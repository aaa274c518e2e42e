"""Deprecated old path ``odokit.robot`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "DiffDrive": "odokit.core.robot",
        "WheelNoise": "odokit.core.error_model",
    },
)

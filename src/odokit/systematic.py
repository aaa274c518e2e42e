"""Deprecated old path ``odokit.systematic`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "PARAMETERS": "odokit.core.systematic",
        "SystematicErrors": "odokit.core.systematic",
        "pose_error": "odokit.core.systematic",
        "sensitivities": "odokit.core.systematic",
    },
)

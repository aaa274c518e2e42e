"""Deprecated old path ``odokit.online`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "OdometryEstimator": "odokit.core.online",
        "twist": "odokit.core.online",
    },
)

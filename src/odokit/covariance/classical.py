"""Deprecated old path ``odokit.covariance.classical`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "classical_jacobians": "odokit.core.classical",
        "classical_predict": "odokit.core.classical",
        "classical_step": "odokit.core.classical",
    },
)

"""Deprecated old path ``odokit.covariance.banana`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "Banana": "odokit.core.banana",
        "fit_banana": "odokit.core.banana",
    },
)

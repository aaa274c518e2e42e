"""Deprecated old path ``odokit.covariance.exact`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "ExactMoments": "odokit.core.exact",
        "exact_moments": "odokit.core.exact",
    },
)

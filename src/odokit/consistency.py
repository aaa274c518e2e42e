"""Deprecated old path ``odokit.consistency`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "CHI2_3DOF_95": "odokit.core.stats",
        "ConsistencyResult": "odokit.studies.consistency",
        "measure": "odokit.studies.consistency",
    },
)

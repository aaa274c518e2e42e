"""Deprecated old path ``odokit.montecarlo`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "SimulationError": "odokit.core.montecarlo",
        "SimulationResult": "odokit.core.montecarlo",
        "simulate": "odokit.core.montecarlo",
    },
)

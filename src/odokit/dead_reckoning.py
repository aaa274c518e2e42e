"""Deprecated old path ``odokit.dead_reckoning`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "DeadReckoning": "odokit.core.dead_reckoning",
        "dead_reckon": "odokit.core.dead_reckoning",
    },
)

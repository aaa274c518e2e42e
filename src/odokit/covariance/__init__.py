"""Deprecated old path ``odokit.covariance`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "arc_covariance": "odokit.core.chong_kleeman",
        "eq25_printed": "odokit.core.chong_kleeman",
        "propagate": "odokit.core.chong_kleeman:propagate_arc",
        "spot_turn_covariance": "odokit.core.chong_kleeman",
        "straight_line_covariance": "odokit.core.chong_kleeman",
    },
)

"""Deprecated old path ``odokit.sizing`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "CHI2_2DOF_95": "odokit.core.stats",
        "SizingResult": "odokit.core.sizing",
        "ellipse_95_semi_major": "odokit.core.sizing",
        "required_scale": "odokit.core.sizing",
    },
)

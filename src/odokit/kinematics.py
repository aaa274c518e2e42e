"""Deprecated old path ``odokit.kinematics`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "arc_input_jacobians": "odokit.core.kinematics",
        "arc_jacobians": "odokit.core.kinematics",
        "arc_step": "odokit.core.kinematics",
        "integrate": "odokit.core.kinematics",
        "wheel_increments": "odokit.core.kinematics",
    },
)

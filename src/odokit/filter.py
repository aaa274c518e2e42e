"""Deprecated old path ``odokit.filter`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "Fix": "odokit.core.ekf",
        "PoseEKF": "odokit.core.ekf",
        "run_with_fixes": "odokit.core.ekf",
    },
)

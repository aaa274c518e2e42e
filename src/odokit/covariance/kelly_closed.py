"""Deprecated old path ``odokit.covariance.kelly_closed`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "TABLE2_ERRATA": "odokit.core.kelly.closed_form",
        "arc_direct": "odokit.core.kelly.closed_form",
        "arc_integrated": "odokit.core.kelly.closed_form",
        "line_direct": "odokit.core.kelly.closed_form",
        "line_integrated": "odokit.core.kelly.closed_form",
        "moment_matrices": "odokit.core.kelly.closed_form",
    },
)

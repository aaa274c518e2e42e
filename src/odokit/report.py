"""Deprecated old path ``odokit.report`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "write_report": "odokit.studies.report",
    },
)

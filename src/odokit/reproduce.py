"""Deprecated old path ``odokit.reproduce`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "ReproRow": "odokit.studies.reproduce",
        "reproduce_chong_kleeman": "odokit.studies.reproduce",
        "to_csv": "odokit.studies.reproduce",
        "to_markdown": "odokit.studies.reproduce",
    },
)

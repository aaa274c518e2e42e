"""Deprecated old path ``odokit.calibration.real_robot`` (see :mod:`odokit._deprecated`)."""

from odokit._deprecated import forward

__getattr__ = forward(
    __name__,
    {
        "RealRobotStudy": "odokit.studies.real_robot",
        "run_study": "odokit.studies.real_robot",
    },
)

"""What calibration needs of a run: ground truth and encoder ticks at the same instants.

Any object with these four attributes will do (a structural protocol): the OptiOdom reader's
runs (:class:`odokit.io.optiodom.OptiOdomRun`), or a user's own recordings. Shapes: ``t``
(N + 1,) s; ``gt`` (N + 1, 3) ground-truth poses ``[x, y, theta]`` in a world frame, the
heading accumulated (not wrapped); ``ticks_left``, ``ticks_right`` (N,) tick increments of
each sample (the cycle ending at ``t[1:]``).
"""

from __future__ import annotations

from typing import Protocol

from odokit._validation import FloatArray
from odokit.core.robot import DiffDrive

__all__ = ["GROUND_TRUTH_SIGMA", "RunWithTruth", "wheel_distances"]

# Standard deviations of a motion-capture ground truth's own pose error, x, y (m) and theta
# (rad): the default wherever a ground truth is compared with odometry.
GROUND_TRUTH_SIGMA = (1e-3, 1e-3, 2e-3)


class RunWithTruth(Protocol):
    """A run with ground truth (module docstring)."""

    @property
    def t(self) -> FloatArray: ...

    @property
    def gt(self) -> FloatArray: ...

    @property
    def ticks_left(self) -> FloatArray: ...

    @property
    def ticks_right(self) -> FloatArray: ...


def wheel_distances(run: RunWithTruth, robot: DiffDrive) -> tuple[FloatArray, FloatArray]:
    """The run's per-sample wheel distances under ``robot``'s geometry, m."""
    return robot.wheel_distances(run.ticks_left, run.ticks_right)

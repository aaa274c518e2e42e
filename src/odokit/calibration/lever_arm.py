"""The marker's lever arm: a motion-capture marker away from the axle centre moves the
ground truth's position by ``(R(theta) - I) l`` relative to the start, which only runs that
end turned from their start heading reveal; its generalised least-squares estimate from
end errors (what :func:`odokit.calibration.validation.validate` removes and adds the
uncertainty of)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from odokit.errors import OdokitInputError

__all__ = ["MAX_LEVER_ARM", "lever_arm_gls", "lever_columns"]

# m: a marker further than this from the axle centre is on no robot odokit scores (the
# bundled robot's is a few cm); an estimate beyond it is the runs' own error absorbed
MAX_LEVER_ARM = 2.0


def lever_columns(heading: float) -> np.ndarray:
    """``d e / d l`` (3, 2): a marker at ``l`` (robot frame, m) from the axle centre adds
    ``(R(theta) - I) l`` to the position error of a pose at ``theta`` relative to the start."""
    c, s = math.cos(heading), math.sin(heading)
    return np.array([[c - 1.0, -s], [s, c - 1.0], [0.0, 0.0]])


def lever_arm_gls(
    errors: Sequence[np.ndarray], covs: Sequence[np.ndarray], columns: Sequence[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """GLS estimate of one marker lever arm from end errors, and its covariance (2, 2).

    Runs that end facing their start heading carry no information on it (their columns
    vanish); with none that turned, the estimate is 0 with zero covariance. An estimate
    beyond :data:`MAX_LEVER_ARM` by more than 2 of its standard deviations (along it)
    raises :class:`~odokit.errors.OdokitInputError`: what it absorbs is the runs' error,
    not a marker's offset. A far estimate that is poorly determined (runs that end barely
    turned: the estimate is about the end error over the end heading) is no alarm: its
    covariance carries it.
    """
    a, b = np.zeros((2, 2)), np.zeros(2)
    for e, c, x in zip(errors, covs, columns, strict=True):
        w = np.linalg.solve(c, x)
        a += x.T @ w
        b += w.T @ e
    if np.linalg.cond(a) > 1e12:
        return np.zeros(2), np.zeros((2, 2))
    cov = np.linalg.inv(a)
    lever = cov @ b
    size = float(np.hypot(*lever))
    sd = math.sqrt(float(lever @ cov @ lever)) / size if size > 0 else 0.0
    if size - 2.0 * sd > MAX_LEVER_ARM:
        raise OdokitInputError(
            f"Expected the ground-truth marker within {MAX_LEVER_ARM:g} m of the axle centre, "
            f"got a lever arm of {size:.3g} +- {sd:.2g} m from the end errors of the runs that "
            "end turned: their ground truth does not follow their wheels (another run's, or "
            "another unit?); score without it with lever_arm=False (--no-lever-arm)"
        )
    return lever, cov

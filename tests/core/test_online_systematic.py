"""The online estimator carries the calibrated parameters' uncertainty: its sensitivity
``S`` one reading at a time, its covariance the random part plus ``S Sigma_p S^T``, equal to
the batch ``dead_reckon(..., systematic=)`` (issue 20 item 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odokit.core.dead_reckoning import dead_reckon
from odokit.core.error_model import SlipNoise, WheelNoise
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import SystematicUncertainty
from odokit.errors import OdokitInputError

ROBOT = DiffDrive(0.2, 0.084, 0.083, ticks_per_rev=2000.0)
SIGMA = np.array([[4e-6, 3e-6, 0.0], [3e-6, 4e-6, 0.0], [0.0, 0.0, 0.6e-3**2]])
NAMES = ("left_scale", "right_scale", "wheel_base")


def _ticks() -> tuple[np.ndarray, np.ndarray]:
    """Increments of a square with spot turns, then an arc, a little jitter (seeded)."""
    rng = np.random.default_rng(3)
    left, right = [], []
    for _ in range(4):
        left += [60] * 80
        right += [60] * 80
        left += [-25] * 30
        right += [25] * 30
    left += [40] * 120
    right += [62] * 120
    jitter = rng.integers(-2, 3, size=(2, len(left)))
    return np.array(left) + jitter[0], np.array(right) + jitter[1]


@pytest.mark.parametrize(
    ("names", "noise"),
    [
        (NAMES, WheelNoise(1e-3, 2e-3)),
        (("wheel_base", "left_scale"), WheelNoise(1e-3, 2e-3) + SlipNoise(along=1e-3)),
    ],
)
def test_estimator_equals_batch_dead_reckon_with_systematic(names, noise) -> None:  # type: ignore[no-untyped-def]
    idx = [NAMES.index(n) for n in names]
    u = SystematicUncertainty(names, SIGMA[np.ix_(idx, idx)])
    tl, tr = _ticks()
    est = OdometryEstimator(ROBOT, noise, systematic=u)
    est.update(0.0, 0, 0)
    cl, cr = np.cumsum(tl), np.cumsum(tr)
    for k in range(tl.size):
        est.update(0.05 * (k + 1), int(cl[k]), int(cr[k]))
    dl, dr = tl * ROBOT.left_distance_per_tick, tr * ROBOT.right_distance_per_tick
    batch = dead_reckon(dl, dr, ROBOT.wheel_base, noise=noise, systematic=u, engine="numpy")
    scale = float(np.max(np.abs(batch.cov)))
    np.testing.assert_allclose(est.pose, batch.pose, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(est.cov, batch.cov, rtol=0.0, atol=1e-12 * scale)
    assert batch.sensitivity is not None and est.sensitivity is not None
    np.testing.assert_allclose(est.sensitivity, batch.sensitivity[-1], rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(est.random_cov, batch.random_cov, rtol=0.0, atol=1e-12 * scale)
    # the term is there: a 0.6 mm wheel-base sd over four quarter turns and the arc
    plain = OdometryEstimator(ROBOT, noise)
    plain.update_distances(1.0, 0.0, 0.0)
    for a, b in zip(dl, dr, strict=True):
        plain.update_distances(0.05, float(a), float(b))
    assert est.cov[2, 2] > plain.cov[2, 2] + (0.6e-3 / ROBOT.wheel_base * 1.5 * math.pi) ** 2


def test_estimator_continues_from_a_state_and_refuses_bad_sensitivity() -> None:
    u = SystematicUncertainty(NAMES, SIGMA)
    tl, tr = _ticks()
    dl, dr = tl * ROBOT.left_distance_per_tick, tr * ROBOT.right_distance_per_tick
    whole = dead_reckon(dl, dr, ROBOT.wheel_base, 1e-3, 2e-3, systematic=u, engine="numpy")
    first = OdometryEstimator(ROBOT, WheelNoise(1e-3, 2e-3), systematic=u)
    for a, b in zip(dl[:200], dr[:200], strict=True):
        first.update_distances(0.05, float(a), float(b))
    second = OdometryEstimator(ROBOT, WheelNoise(1e-3, 2e-3), systematic=u)
    second.reset(first.pose, first.random_cov, first.sensitivity)
    for a, b in zip(dl[200:], dr[200:], strict=True):
        second.update_distances(0.05, float(a), float(b))
    np.testing.assert_allclose(second.cov, whole.cov, rtol=0.0, atol=1e-12 * whole.cov.max())
    with pytest.raises(OdokitInputError, match="`sensitivity`"):
        second.reset((0, 0, 0), None, np.zeros((3, 2)))
    with pytest.raises(OdokitInputError, match="`sensitivity` needs `systematic`"):
        OdometryEstimator(ROBOT).reset((0, 0, 0), None, np.zeros((3, 3)))
    with pytest.raises(OdokitInputError, match="`systematic`"):
        OdometryEstimator(ROBOT, systematic=SIGMA)  # type: ignore[arg-type]
    # a refused reading leaves the sensitivity as it was
    before = second.sensitivity
    with pytest.raises(OdokitInputError):
        second.update_distances(0.05, 1e200, 0.0)
    np.testing.assert_array_equal(second.sensitivity, before)

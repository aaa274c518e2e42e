"""dead_reckon against fine-step integration of Kelly's eq. 9 on random multi-segment paths."""

from __future__ import annotations

import numpy as np
import pytest

from odokit import dead_reckon
from references import kelly_fine_step, relerr


def random_path(rng: np.random.Generator, n: int) -> np.ndarray:
    """Arcs, near-straight arcs, exact lines and turns on the spot, forward and backward."""
    moves = []
    for _ in range(n):
        kind = rng.integers(4)
        d = rng.uniform(-3.0, 3.0)
        if kind == 0:  # general arc
            moves.append((d, rng.uniform(-3.0, 3.0)))
        elif kind == 1:  # near straight: |L - R| from 1e-12 to 1e-4
            moves.append((d, d + rng.choice([-1, 1]) * 10.0 ** rng.uniform(-12, -4)))
        elif kind == 2:  # exactly straight
            moves.append((d, d))
        else:  # turn on the spot
            moves.append((-d, d))
    return np.array(moves)


@pytest.mark.parametrize("seed", range(8))
def test_multi_segment_paths(seed: int) -> None:
    rng = np.random.default_rng(seed)
    moves = random_path(rng, int(rng.integers(2, 9)))
    b = rng.uniform(0.2, 0.8)
    kl, kr = rng.uniform(0.0, 0.02, size=2)
    pose0 = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-4, 4)])
    a = rng.normal(size=(3, 3)) * [0.05, 0.05, 0.02]
    cov0 = a @ a.T
    ref_pose, ref_cov = kelly_fine_step(moves, b, kl, kr, pose0, cov0)
    r = dead_reckon(moves[:, 0], moves[:, 1], b, kl, kr, pose0=pose0, cov0=cov0)
    np.testing.assert_allclose(r.pose, ref_pose, rtol=0, atol=1e-12 * np.abs(moves).sum())
    assert relerr(r.cov, ref_cov) < 1e-11


def test_fine_step_reference_detects_a_wrong_model() -> None:
    # the reference is sensitive enough to tell the wheel model from the classical one
    from odokit import classical_predict

    moves = np.array([[3.0, 1.0], [1.0, 2.0]])
    _, ref = kelly_fine_step(moves, 0.4, 0.01, 0.01, np.zeros(3), np.zeros((3, 3)))
    c = classical_predict(moves[:, 0], moves[:, 1], 0.4, 0.01, 0.01)
    assert relerr(c.cov, ref) > 0.05

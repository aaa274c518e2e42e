"""Every Jacobian against central finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from odokit import arc_jacobians, arc_step
from odokit.core.classical import classical_jacobians


def fd(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:  # type: ignore[no-untyped-def]
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h * max(1.0, abs(x[i]))
        cols.append((f(x + e) - f(x - e)) / (2 * e[i]))
    return np.stack(cols, axis=-1)


CASES = [
    (0.3, 1.2),  # arc
    (1.0, 1.0),  # straight
    (1.0, 1.0 + 1e-9),  # near straight
    (-0.4, 0.4),  # turn on the spot
    (0.0, 0.0),  # no motion
    (-2.0, -0.5),  # backward
    (5.0, -3.0),  # large turn
]


@pytest.mark.parametrize(("dl", "dr"), CASES)
def test_arc_jacobians(dl: float, dr: float) -> None:
    pose = np.array([0.7, -1.3, 2.1])
    b = 0.35
    j_pose, j_wheels = arc_jacobians(pose, dl, dr, b)
    num_pose = fd(lambda p: arc_step(p, dl, dr, b), pose)
    num_wheels = fd(lambda w: arc_step(pose, w[0], w[1], b), np.array([dl, dr]))
    np.testing.assert_allclose(j_pose, num_pose, atol=1e-8)
    np.testing.assert_allclose(j_wheels, num_wheels, atol=1e-8)


@pytest.mark.parametrize(("d", "a"), [(1.0, 0.0), (2.0, 0.4), (-1.5, -2.0), (0.0, 1.0)])
def test_classical_jacobians(d: float, a: float) -> None:
    from odokit.core.classical import classical_step

    pose = np.array([0.2, 0.1, -0.6])
    j_pose, j_input = classical_jacobians(pose, d, a)
    step = lambda p, u: classical_step(p, None, u[0], u[1], 0.0, 0.0)[0]  # noqa: E731
    np.testing.assert_allclose(j_pose, fd(lambda p: step(p, (d, a)), pose), atol=1e-8)
    np.testing.assert_allclose(j_input, fd(lambda u: step(pose, u), np.array([d, a])), atol=1e-8)


def test_transition_matrix_form() -> None:
    """d pose1 / d pose0 is Kelly's Phi: [[1, 0, -dy], [0, 1, dx], [0, 0, 1]]."""
    pose = np.array([1.0, 2.0, 0.3])
    p1 = arc_step(pose, 1.0, 1.4, 0.4)
    j_pose, _ = arc_jacobians(pose, 1.0, 1.4, 0.4)
    expected = np.array([[1, 0, -(p1[1] - pose[1])], [0, 1, p1[0] - pose[0]], [0, 0, 1]])
    np.testing.assert_allclose(j_pose, expected, atol=1e-15)

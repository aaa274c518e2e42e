"""The classical model: the paper's inconsistency example, both matrices exactly."""

from __future__ import annotations

import numpy as np

from odokit import classical_predict, classical_step, dead_reckon


def test_inconsistency_example() -> None:
    """Chong & Kleeman section 1: (i) one move 2D; (ii) D then D."""
    d, vd, va = 1.5, 0.02, 0.003
    _, one = classical_step([0, 0, 0], None, 2 * d, 0.0, vd, va)
    expected_one = np.array([[vd, 0, 0], [0, 4 * d * d * va, 2 * d * va], [0, 2 * d * va, va]])
    np.testing.assert_allclose(one, expected_one, rtol=1e-15, atol=0)
    p, c = classical_step([0, 0, 0], None, d, 0.0, vd, va)
    _, two = classical_step(p, c, d, 0.0, vd, va)
    # the paper prints "5 D^2 s_a1": the square on s_a1 is lost in print
    expected_two = np.array(
        [[2 * vd, 0, 0], [0, 5 * d * d * va, 3 * d * va], [0, 3 * d * va, 2 * va]]
    )
    np.testing.assert_allclose(two, expected_two, rtol=1e-15, atol=0)
    # even with Cov(u0) = 2 Cov(u1) the two disagree: the model is inconsistent
    _, one2 = classical_step([0, 0, 0], None, 2 * d, 0.0, 2 * vd, 2 * va)
    assert not np.allclose(one2, two)


def test_wheel_model_is_consistent_where_classical_is_not() -> None:
    whole = dead_reckon([2.0], [2.0], 0.4, 0.01, 0.01)
    halves = dead_reckon([1.0, 1.0], [1.0, 1.0], 0.4, 0.01, 0.01)
    np.testing.assert_allclose(whole.cov, halves.cov, rtol=1e-13)
    cw = classical_predict([2.0], [2.0], 0.4, 0.01, 0.01)
    ch = classical_predict([1.0, 1.0], [1.0, 1.0], 0.4, 0.01, 0.01)
    assert abs(cw.cov[1, 1] - ch.cov[1, 1]) > 0.1 * cw.cov[1, 1]


def test_classical_predict_noise_mapping() -> None:
    # var_D = (kL^2|L| + kR^2|R|)/4, var_alpha = (kL^2|L| + kR^2|R|)/B^2, uncorrelated
    r = classical_predict([1.0], [3.0], 0.5, 0.02, 0.01)
    q = 0.02**2 * 1.0 + 0.01**2 * 3.0
    _, c = classical_step([0, 0, 0], None, 2.0, 4.0, q / 4, q / 0.25)
    np.testing.assert_allclose(r.cov, c, rtol=1e-15)
    assert r.poses.shape == (2, 3)

"""Relative poses and their covariances (odokit.core.relative), without GTSAM.

Referees: dead reckoning of a whole log (composition must reproduce its covariance) and
seeded Monte Carlo with tolerances from the sampling error of a covariance element.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from odokit import dead_reckon
from odokit.core.relative import (
    between_factor_covariance,
    body_to_world_covariance,
    compose,
    compose_covariance,
    relative_covariance,
    relative_pose,
)
from odokit.errors import OdokitInputError


def _cov_close(samples: np.ndarray, cov: np.ndarray, z: float = 4.5) -> None:
    """Each element of the sample covariance within ``z`` standard errors of ``cov``.

    For Gaussian samples the standard error of the (i, j) sample covariance is
    ``sqrt((C_ii C_jj + C_ij^2) / M)``.
    """
    m = samples.shape[0]
    emp = np.cov(samples, rowvar=False)
    se = np.sqrt((np.outer(np.diag(cov), np.diag(cov)) + cov**2) / m)
    assert np.all(np.abs(emp - cov) <= z * se), (emp, cov, se)


def _log(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    dl = rng.uniform(0.0, 0.02, n)
    dr = dl + rng.uniform(-0.004, 0.01, n)
    return dl, dr


def test_relative_pose_and_compose_are_inverse() -> None:
    rng = np.random.default_rng(1)
    a = rng.normal(size=(50, 3))
    b = rng.normal(size=(50, 3))
    np.testing.assert_allclose(compose(a, relative_pose(a, b)), b, atol=1e-12)


def test_composing_window_covariances_reproduces_dead_reckoning() -> None:
    """The world covariance at j = head-to-tail of (pose i, cov i) and window i..j from 0."""
    rng = np.random.default_rng(2)
    dl, dr = _log(rng, 400)
    full = dead_reckon(dl, dr, 0.2, 0.002, 0.003, cov0=np.diag([1e-4, 2e-4, 1e-3]))
    for i, j in [(0, 400), (50, 120), (137, 399), (200, 201)]:
        w = dead_reckon(dl[i:j], dr[i:j], 0.2, 0.002, 0.003)
        np.testing.assert_allclose(relative_pose(full.poses[i], full.poses[j]), w.pose, atol=1e-12)
        got = compose_covariance(full.poses[i], full.covs[i], w.pose, w.cov)
        np.testing.assert_allclose(got, full.covs[j], rtol=1e-9, atol=1e-18)


def test_window_from_origin_is_the_relative_covariance_in_frame_i() -> None:
    """The same window started at a rotated pose: its covariance is the rotated one."""
    rng = np.random.default_rng(3)
    dl, dr = _log(rng, 100)
    w0 = dead_reckon(dl, dr, 0.2, 0.002, 0.003)
    w1 = dead_reckon(dl, dr, 0.2, 0.002, 0.003, pose0=(1.0, -2.0, 0.9))
    np.testing.assert_allclose(
        body_to_world_covariance([0.0, 0.0, 0.9], w0.cov), w1.cov, rtol=1e-10, atol=1e-18
    )


def test_relative_covariance_against_monte_carlo() -> None:
    rng = np.random.default_rng(4)
    a, b = np.array([1.0, 2.0, 0.7]), np.array([1.5, 2.4, 1.9])
    ca = np.array([[4e-6, 1e-6, 2e-7], [1e-6, 3e-6, -1e-7], [2e-7, -1e-7, 1e-6]])
    cb = np.diag([2e-6, 5e-6, 3e-6])
    m = 200_000
    sa = rng.multivariate_normal(a, ca, m)
    sb = rng.multivariate_normal(b, cb, m)
    _cov_close(relative_pose(sa, sb), relative_covariance(a, ca, b, cb))


def test_between_factor_covariance_is_the_end_frame_rotation() -> None:
    """Error z^-1 T for T = z + e (frame-a coordinates): translation rotated by -theta_z."""
    rng = np.random.default_rng(5)
    z = np.array([0.3, 0.1, 1.2])
    c = np.array([[4e-6, 1e-6, 2e-6], [1e-6, 3e-6, -1e-6], [2e-6, -1e-6, 5e-6]])
    t = rng.multivariate_normal(z, c, 200_000)
    # relative_pose(z, t) is z^-1 T in the [x, y, theta] coordinates of the end frame
    _cov_close(relative_pose(z, t), between_factor_covariance(z, c))


def test_broadcast_shapes() -> None:
    p = np.zeros((4, 5, 3))
    c = np.broadcast_to(np.eye(3), (4, 5, 3, 3))
    assert relative_pose(p, p).shape == (4, 5, 3)
    assert compose_covariance(p, c, p, c).shape == (4, 5, 3, 3)
    assert relative_covariance(p, c, p, c).shape == (4, 5, 3, 3)
    assert between_factor_covariance(p, c).shape == (4, 5, 3, 3)


def test_missing_gtsam_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from odokit.studies.factor_graph import import_gtsam

    monkeypatch.setitem(sys.modules, "gtsam", None)
    with pytest.raises(OdokitInputError, match=r"pip install 'odokit\[graph\]'"):
        import_gtsam()

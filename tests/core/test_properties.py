"""Properties: symmetry, positive semi-definiteness, equivariance, reversal, batch shapes."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from odokit import arc_covariance, dead_reckon
from references import relerr

dist = st.floats(-50.0, 50.0, allow_nan=False)


@st.composite
def moves(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    n = draw(st.integers(1, 12))
    dl, dr = [], []
    for _ in range(n):
        left = draw(dist)
        kind = draw(st.sampled_from(["arc", "line", "near", "spot", "still"]))
        right = {
            "arc": draw(dist),
            "line": left,
            "near": left + draw(st.floats(-1e-9, 1e-9)),
            "spot": -left,
            "still": 0.0,
        }[kind]
        if kind == "still":
            left = 0.0
        dl.append(left)
        dr.append(right)
    return np.array(dl), np.array(dr)


@given(moves(), st.floats(0.05, 2.0), st.floats(0.0, 0.05), st.floats(0.0, 0.05))
def test_symmetric_and_psd(
    m: tuple[np.ndarray, np.ndarray], b: float, kl: float, kr: float
) -> None:
    dl, dr = m
    r = dead_reckon(dl, dr, b, kl, kr)
    assert np.array_equal(r.covs, np.swapaxes(r.covs, -1, -2))  # exactly
    for p in r.covs:
        d = np.sqrt(np.diag(p))
        assert np.all(np.diag(p) >= 0.0)
        if np.all(d > 0):
            # exactly singular covariances (one wheel noiseless, straight lines) come out
            # with a normalized eigenvalue of +-(rounding): entries carry relative errors
            # of about eps times the cancellation of the running sums (paths to 50 m)
            assert np.linalg.eigvalsh(p / np.outer(d, d)).min() >= -1e-10


@given(st.floats(-30, 30), st.floats(-30, 30), st.floats(-7, 7), st.floats(-7, 7))
def test_rotation_equivariance(left: float, right: float, theta0: float, rot: float) -> None:
    """Starting rotated by ``rot`` rotates the covariance by ``rot``."""
    a = arc_covariance(left, right, 0.4, 0.01, 0.02, heading0=theta0)
    b = arc_covariance(left, right, 0.4, 0.01, 0.02, heading0=theta0 + rot)
    c, s = np.cos(rot), np.sin(rot)
    r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    assert relerr(b, r @ a @ r.T) < 1e-12


def test_translation_invariance() -> None:
    cov0 = np.diag([1e-4, 1e-4, 1e-3])
    a = dead_reckon([1.0, 2.0], [1.5, 1.0], 0.4, 0.01, 0.01, pose0=(0, 0, 0.3), cov0=cov0)
    b = dead_reckon([1.0, 2.0], [1.5, 1.0], 0.4, 0.01, 0.01, pose0=(1e4, -3e3, 0.3), cov0=cov0)
    assert relerr(b.cov, a.cov) < 1e-12
    np.testing.assert_allclose(b.poses - a.poses, [[1e4, -3e3, 0]] * 3, atol=1e-11)


@given(st.floats(-30, 30), st.floats(-30, 30), st.floats(-7, 7))
def test_backward_is_mirror_of_forward(left: float, right: float, theta0: float) -> None:
    """pose(-L, -R) = M pose(L, R) with M = diag(-1, 1, -1) in the start frame, and the
    wheel noise is the same (variance k^2 |d|), so Cov(backward) = M Cov(forward) M."""
    m = np.diag([-1.0, 1.0, -1.0])
    f = arc_covariance(left, right, 0.4, 0.01, 0.02)
    bk = arc_covariance(-left, -right, 0.4, 0.01, 0.02)
    assert relerr(m @ f @ m, bk) < 1e-12
    # and the mean: exact arcs mirror too
    from odokit import arc_step

    pf = arc_step([0, 0, 0], left, right, 0.4)
    pb = arc_step([0, 0, 0], -left, -right, 0.4)
    np.testing.assert_allclose(pb, m @ pf, rtol=0, atol=1e-13 * (1 + abs(left) + abs(right)))


def test_batch_shapes_broadcast() -> None:
    dl = np.linspace(-1, 1, 12).reshape(3, 4)
    out = arc_covariance(dl, 0.5, 0.4, 0.01, 0.01, heading0=np.zeros((1, 4)))
    assert out.shape == (3, 4, 3, 3)
    for i, j in np.ndindex(3, 4):
        # the series length adapts to the batch's largest angle: equal to rounding
        one = arc_covariance(dl[i, j], 0.5, 0.4, 0.01, 0.01)
        np.testing.assert_allclose(out[i, j], one, rtol=1e-14, atol=0)
    assert arc_covariance(1.0, 2.0, 0.4).shape == (3, 3)

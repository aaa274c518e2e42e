"""Every covariance a public function returns is symmetric PSD within rounding.

Random paths (hypothesis) with the singular points drawn on purpose (straight lines,
turns on the spot, zero motion, one wheel noiseless, rank-deficient or zero start
covariances), started near the origin and 1e6 m from it.

"PSD within rounding" is :func:`odokit.core.checks.is_psd`: the smallest eigenvalue at
least ``-rtol`` times the 2-norm. Rounding of the products and sums that make an n x n
covariance perturbs its eigenvalues by a few ulp of its norm each; ``RTOL = 1e-13``
(450 eps) covers a path of a few dozen of them. Symmetry is required exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from odokit import OdokitInputError, arc_covariance, classical_predict, dead_reckon, propagate_arc
from odokit.core.banana import fit_banana
from odokit.core.checks import is_psd
from odokit.core.ekf import Fix, PoseEKF
from odokit.core.error_model import ErrorModel, WheelNoise
from odokit.core.exact import exact_moments
from odokit.core.kelly.propagation import propagate
from odokit.core.kelly.sources import EncoderNoise
from odokit.core.online import OdometryEstimator
from odokit.core.robot import DiffDrive
from odokit.core.trajectory import Trajectory

RTOL = 1e-13
B = 0.4

wheel = st.one_of(st.floats(-5.0, 5.0), st.sampled_from([0.0, 1.0, -1.0, 1e-9]))


@st.composite
def moves(draw: st.DrawFn, max_size: int = 5) -> tuple[np.ndarray, np.ndarray]:
    n = draw(st.integers(1, max_size))
    dl, dr = [], []
    for _ in range(n):
        left = draw(wheel)
        kind = draw(st.sampled_from(["any", "line", "spot"]))
        right = {"any": draw(wheel), "line": left, "spot": -left}[kind]
        dl.append(left)
        dr.append(right)
    return np.array(dl), np.array(dr)


noise = st.tuples(
    st.one_of(st.just(0.0), st.floats(1e-5, 0.05)), st.one_of(st.just(0.0), st.floats(1e-5, 0.05))
)
start = st.sampled_from([(0.0, 0.0), (1e6, -1e6), (-3e5, 8e5)]).flatmap(
    lambda xy: st.floats(-7.0, 7.0).map(lambda th: (*xy, th))
)


@st.composite
def cov0(draw: st.DrawFn) -> np.ndarray:
    rank = draw(st.integers(0, 3))
    seed = draw(st.integers(0, 2**31))
    scale = draw(st.floats(1e-6, 1e-1))
    a = np.random.default_rng(seed).normal(size=(3, rank)) * scale
    return a @ a.T


def assert_psd(c: np.ndarray) -> None:
    c = np.asarray(c)
    assert np.all(np.isfinite(c))
    assert np.array_equal(c, np.swapaxes(c, -1, -2))
    for m in c.reshape(-1, 3, 3) if c.ndim > 2 else [c]:
        assert is_psd(m, RTOL), np.linalg.eigvalsh(m)


@given(moves(), noise, start, cov0())
def test_dead_reckon(m, k, p0, c0) -> None:  # type: ignore[no-untyped-def]
    for engine in ("numpy", "auto"):
        assert_psd(dead_reckon(*m, B, *k, pose0=p0, cov0=c0, engine=engine).covs)


@given(moves(1), noise, start, cov0())
def test_arc_covariance_and_propagate_arc(m, k, p0, c0) -> None:  # type: ignore[no-untyped-def]
    assert_psd(arc_covariance(m[0], m[1], B, *k, heading0=p0[2]))
    assert_psd(propagate_arc(p0, c0, float(m[0][0]), float(m[1][0]), B, *k).cov)


@given(moves(), noise, start, cov0())
def test_classical_predict(m, k, p0, c0) -> None:  # type: ignore[no-untyped-def]
    assert_psd(classical_predict(*m, B, *k, pose0=p0, cov0=c0).covs)


@given(moves(), noise, start, cov0(), st.floats(0.0, 1e-3))
def test_kelly_propagate(m, k, p0, c0, alpha) -> None:  # type: ignore[no-untyped-def]
    model = ErrorModel((WheelNoise(*k), EncoderNoise(alpha)))
    traj = Trajectory.from_wheels(*m, B, p0)
    assert_psd(propagate(traj, model, c0).covs)


@settings(max_examples=200)
@given(moves(), noise, start, cov0())
def test_exact_moments(m, k, p0, c0) -> None:  # type: ignore[no-untyped-def]
    """The issue's failures: raw moments minus the mean's outer product (50 of 200 random
    paths not PSD, negative variances at 1e6 m) and a Richardson step that left the cone."""
    r = exact_moments(*m, B, *k, pose0=p0, cov0=c0)
    assert_psd(r.cov)
    assert r.error < 1e-4


@settings(max_examples=15)
@given(moves(3), st.tuples(st.floats(0.01, 0.1), st.floats(0.01, 0.1)), start)
def test_fit_banana(m, k, p0) -> None:  # type: ignore[no-untyped-def]
    if dead_reckon(*m, B, *k).cov[2, 2] < 1e-100:
        with pytest.raises(OdokitInputError, match="heading variance"):
            fit_banana(*m, B, *k, pose0=p0)
        return
    b = fit_banana(*m, B, *k, pose0=p0)
    assert_psd(b.cov_xi)
    assert_psd(b.cartesian_moments()[1])


@st.composite
def readings(draw: st.DrawFn) -> list[tuple[float, float, float]]:
    n = draw(st.integers(1, 30))
    return [
        (draw(st.floats(1e-3, 0.2)), draw(st.floats(-0.2, 0.2)), draw(st.floats(-0.2, 0.2)))
        for _ in range(n)
    ]


ROBOT = DiffDrive(B, 0.084, 0.085, 2796.8)


@given(readings(), noise, start, cov0())
def test_online_estimator(r, k, p0, c0) -> None:  # type: ignore[no-untyped-def]
    est = OdometryEstimator(ROBOT, WheelNoise(*k), pose0=p0, cov0=c0)
    for dt, dl, dr in r:
        est.update_distances(dt, dl, dr)
        assert_psd(est.cov)
        assert_psd(est.twist_cov)


@given(
    st.lists(st.tuples(st.integers(-400, 400), st.integers(-400, 400)), min_size=1, max_size=20),
    noise,
    start,
    cov0(),
    st.integers(0, 2**31),
)
def test_ekf(steps, k, p0, c0, seed) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    f = PoseEKF(ROBOT, WheelNoise(*k), pose0=p0, cov0=c0)
    f.update(0.0, 0, 0)
    cl = cr = 0
    for i, (a, b) in enumerate(steps, start=1):
        cl, cr = cl + a, cr + b
        f.update(0.05 * i, cl, cr)
        if rng.random() < 0.4:
            m = int(rng.choice([2, 3]))
            z = f.pose[:m] + rng.normal(size=m) * 0.01
            f.correct(Fix(0.05 * i, z, np.eye(m) * 10 ** rng.uniform(-8, -2)))
        assert_psd(f.cov)

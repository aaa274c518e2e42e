"""Kelly's general engine: equivalences, sources, quantization by Monte Carlo, far from origin."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from odokit import OdokitInputError, dead_reckon
from odokit.core.kelly import (
    CorrelatedEncoderGyro,
    EncoderNoise,
    ErrorModel,
    GyroNoise,
    InputDensity,
    Quantization,
    Trajectory,
    WheelNoise,
    initial_response,
    input_response,
    input_transition_matrix,
    propagate,
    transition_matrix,
)
from references import relerr

RNG = np.random.default_rng(11)
DL = 0.05 + 0.03 * RNG.standard_normal(300)
DR = 0.05 + 0.03 * RNG.standard_normal(300)
B = 0.4
COV0 = np.diag([1e-4, 2e-4, 3e-5])


def test_wheel_source_is_chong_kleeman_exactly() -> None:
    t = Trajectory.from_wheels(DL, DR, B, (1.0, -2.0, 0.4))
    a = propagate(t, WheelNoise(0.003, 0.002), COV0)
    b = dead_reckon(DL, DR, B, 0.003, 0.002, pose0=(1.0, -2.0, 0.4), cov0=COV0, engine="numpy")
    assert np.array_equal(a.covs, b.covs) and np.array_equal(a.poses, b.poses)


def test_responses_add() -> None:
    t = Trajectory.from_wheels(DL, DR, B, speed=0.5)
    s1, s2 = WheelNoise(0.003, 0.002), GyroNoise(2e-5)
    total = propagate(t, s1 + s2, COV0).covs
    parts = initial_response(t, COV0) + input_response(t, s1) + input_response(t, s2)
    assert max(relerr(total[k], parts[k]) for k in range(1, t.n + 1)) < 1e-13


def test_input_density_reproduces_builtin_sources() -> None:
    t = Trajectory.from_wheels(DL, DR, B, speed=0.5)
    q = np.zeros((t.n, 2, 2))
    q[:, 0, 0] = 1e-4 * 0.5  # alpha |V| per second
    q[:, 1, 1] = 2e-5
    ref = propagate(t, EncoderNoise(1e-4) + GyroNoise(2e-5)).covs
    assert relerr(propagate(t, InputDensity(q)).covs[-1], ref[-1]) < 1e-13
    call = InputDensity(lambda tm: np.broadcast_to(q[0], (tm.size, 2, 2)))
    assert relerr(propagate(t, call).covs[-1], ref[-1]) < 1e-13
    per_len = np.zeros((t.n, 2, 2))
    per_len[:, 0, 0] = 1e-4
    assert (
        relerr(
            propagate(t, InputDensity(per_len, per="length")).cov,
            propagate(t, EncoderNoise(1e-4)).cov,
        )
        < 1e-13
    )


def test_correlation_changes_cross_terms_only_through_q_st() -> None:
    t = Trajectory.from_wheels(DL, DR, B, speed=0.5)
    zero = propagate(t, CorrelatedEncoderGyro(1e-4, 2e-5, 0.0)).cov
    assert relerr(zero, propagate(t, EncoderNoise(1e-4) + GyroNoise(2e-5)).cov) < 1e-13
    pos = propagate(t, CorrelatedEncoderGyro(1e-4, 2e-5, 0.8)).cov
    assert pos[2, 2] == pytest.approx(zero[2, 2], rel=1e-13)
    assert relerr(pos, zero) > 1e-3


def test_transition_matrices() -> None:
    p_t, p_u = np.array([3.0, 1.0, 0.2]), np.array([1.0, -1.0, 0.7])
    phi = transition_matrix(p_t, p_u)
    np.testing.assert_array_equal(phi, [[1, 0, -2.0], [0, 1, 2.0], [0, 0, 1]])
    g = input_transition_matrix(p_t, p_u)
    np.testing.assert_allclose(g, phi @ [[np.cos(0.7), 0], [np.sin(0.7), 0], [0, 1]])
    assert transition_matrix(np.zeros((5, 3)), np.ones((5, 3))).shape == (5, 3, 3)


def test_initial_response_vanishes_on_closed_path() -> None:
    """Kelly 2.4: path independent; on a closed path the initial covariance comes back."""
    n = 64
    t = Trajectory.from_increments(np.full(n, 2 * np.pi / n), np.full(n, 2 * np.pi / n))
    assert np.allclose(t.poses[-1, :2], t.poses[0, :2], atol=1e-12)
    ic = initial_response(t, COV0)
    np.testing.assert_allclose(ic[-1], COV0, atol=1e-16)
    assert relerr(ic[n // 2], COV0) > 0.1


def quantized_monte_carlo(runs: int, res: float, n: int) -> np.ndarray:
    """Counts rounded: each reading's error uniform in [-res/2, res/2], independent."""
    rng = np.random.default_rng(5)
    dl = 0.02 + 0.01 * np.sin(np.arange(n) / 9.0)
    dr = 0.02 + 0.01 * np.cos(np.arange(n) / 7.0)
    ends = np.empty((runs, 3))
    for r in range(runs):
        ql = rng.uniform(-res / 2, res / 2, n + 1)
        qr = rng.uniform(-res / 2, res / 2, n + 1)
        from odokit import integrate

        ends[r] = integrate(dl + np.diff(ql), dr + np.diff(qr), B)[-1]
    return ends


def test_quantization_matches_monte_carlo_and_stays_bounded() -> None:
    res, n, m = 1e-3, 150, 4000
    dl = 0.02 + 0.01 * np.sin(np.arange(n) / 9.0)
    dr = 0.02 + 0.01 * np.cos(np.arange(n) / 7.0)
    t = Trajectory.from_wheels(dl, dr, B)
    model = propagate(t, Quantization(res, res)).covs
    ends = quantized_monte_carlo(m, res, n)
    s = np.cov(ends, rowvar=False)
    d = np.diag(model[-1])
    se = np.sqrt((model[-1] ** 2 + np.outer(d, d)) / (m - 1))
    assert np.all(np.abs(s - model[-1]) <= 4.5 * se)
    # not a random walk: the heading variance is that of two readings' differences
    assert model[-1, 2, 2] == pytest.approx(2 * 2 * res**2 / 12 / B**2, rel=1e-9)
    rw = propagate(t, WheelNoise(np.sqrt(res**2 / 6 / 0.02), np.sqrt(res**2 / 6 / 0.02)))
    assert rw.cov[2, 2] > 50 * model[-1, 2, 2]


ENGINES = [
    "numpy",
    pytest.param(
        "numba",
        marks=pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="no numba"),
    ),
]


@pytest.mark.parametrize("engine", ENGINES)
def test_far_from_origin_matches_step_by_step(engine: str) -> None:
    n = 200_000
    rng = np.random.default_rng(8)
    ds = 0.05 + 0.002 * rng.standard_normal(n)
    dth = 1e-4 * rng.standard_normal(n)
    t = Trajectory.from_increments(ds, dth, (1e4, -1e4, 0.3), speed=0.5)
    model = EncoderNoise(1e-4) + GyroNoise(1e-6)
    covs = propagate(t, model, engine=engine).covs
    inc = sum(s.increments(t) for s in model.sources)
    p = np.zeros((3, 3))
    tm = np.eye(3)
    worst = 0.0
    for i in range(n):
        tm[0, 2] = -(t.poses[i + 1, 1] - t.poses[i, 1])
        tm[1, 2] = t.poses[i + 1, 0] - t.poses[i, 0]
        u = inc[:, i]
        p = tm @ p @ tm.T + np.array([[u[0], u[1], u[2]], [u[1], u[3], u[4]], [u[2], u[4], u[5]]])
        if i % 997 == 0:
            worst = max(worst, relerr(covs[i + 1], p))
    assert worst < 1e-9 and relerr(covs[-1], p) < 1e-9


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: propagate(Trajectory.from_wheels(DL, DR, B), GyroNoise(1e-5)), "time-based"),
        (lambda: Trajectory.from_wheels(DL, DR, B, dt=np.ones(3)), "`dt` to have shape"),
        (lambda: Trajectory.from_wheels(DL, DR, B, dt=-1.0), "`dt` to be >= 0"),
        (lambda: Trajectory.from_wheels(DL, DR, B, dt=1.0, speed=1.0), "either `dt` or"),
        (lambda: CorrelatedEncoderGyro(1e-4, 1e-5, 1.5), "`correlation` in \\[-1, 1\\]"),
        (
            lambda: propagate(Trajectory.from_increments([1.0], [0.0]), Quantization(1e-3, 1e-3)),
            "needs a trajectory built from wheels",
        ),
        (
            lambda: propagate(
                Trajectory.from_wheels(DL, DR, B, speed=1.0), InputDensity(np.zeros((2, 2, 2)))
            ),
            "`q` to have shape",
        ),
        (
            lambda: propagate(
                Trajectory.from_wheels(DL, DR, B, speed=1.0),
                InputDensity(np.tile([[1.0, 2.0], [2.0, 1.0]], (300, 1, 1))),
            ),
            "positive semi-definite",
        ),
        (lambda: EncoderNoise(-1.0), "`alpha` to be >= 0"),
        (lambda: InputDensity(np.zeros((1, 2, 2)), per="meter"), "`per` to be"),
    ],
)
def test_bad_input(build, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(OdokitInputError, match=match):
        build()


def test_model_algebra() -> None:
    m = WheelNoise(0.001, 0.002) + EncoderNoise(1e-4) + (GyroNoise(1e-6) + Quantization(1e-4, 1e-4))
    assert isinstance(m, ErrorModel) and len(m.sources) == 4
    s = m.scaled(4.0)
    assert s.parameters()["k_left"] == pytest.approx(0.002)
    assert s.parameters()["encoder_alpha"] == pytest.approx(4e-4)
    assert s.parameters()["res_left"] == pytest.approx(2e-4)


def test_engines_agree() -> None:
    pytest.importorskip("numba")
    t = Trajectory.from_wheels(DL, DR, B, (3.0, 1.0, -0.5), speed=0.4)
    m = WheelNoise(0.003, 0.002) + CorrelatedEncoderGyro(1e-4, 2e-5, -0.3)
    a = propagate(t, m, COV0, engine="numpy").covs
    b = propagate(t, m, COV0, engine="numba").covs
    assert max(relerr(a[k], b[k]) for k in range(t.n + 1)) < 1e-12

"""Splitting a move into pieces leaves mean and covariance unchanged (Chong & Kleeman 5.1)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from odokit import dead_reckon
from references import relerr

wheel = st.floats(-20.0, 20.0, allow_nan=False)
near = st.floats(-1e-6, 1e-6, allow_nan=False)


@st.composite
def move_and_split(draw: st.DrawFn) -> tuple[float, float, np.ndarray]:
    left = draw(wheel)
    kind = draw(st.sampled_from(["arc", "near-straight", "straight", "spot"]))
    if kind == "arc":
        right = draw(wheel)
    elif kind == "near-straight":
        right = left + draw(near)
    elif kind == "straight":
        right = left
    else:
        right = -left
    n = draw(st.integers(1, 30))
    w = np.array(draw(st.lists(st.floats(0.01, 1.0), min_size=n, max_size=n)))
    return left, right, w / w.sum()


@given(
    move_and_split(),
    st.floats(0.05, 2.0),
    st.floats(0.0, 0.05),
    st.floats(0.0, 0.05),
    st.floats(-7.0, 7.0),
)
def test_split_move_same_mean_and_cov(
    m: tuple[float, float, np.ndarray], b: float, kl: float, kr: float, theta0: float
) -> None:
    left, right, frac = m
    cov0 = np.diag([1e-4, 4e-4, 1e-3])
    pose0 = (1.0, -2.0, theta0)
    whole = dead_reckon([left], [right], b, kl, kr, pose0=pose0, cov0=cov0)
    parts = dead_reckon(left * frac, right * frac, b, kl, kr, pose0=pose0, cov0=cov0)
    scale = max(1.0, abs(left) + abs(right))
    assert np.max(np.abs(parts.pose - whole.pose)) <= 1e-12 * scale
    assert relerr(parts.cov, whole.cov) <= 1e-12

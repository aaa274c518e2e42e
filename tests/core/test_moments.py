"""The 14 arc moments against mpmath quadrature of their definitions."""

from __future__ import annotations

import functools

import mpmath as mp
import numpy as np
import pytest

from odokit.core._moments import MOMENT_NAMES, arc_moments, series_coefficients


@functools.cache
def _gauss_legendre(n: int) -> tuple[list[mp.mpf], list[mp.mpf]]:
    """Gauss-Legendre nodes and weights on [0, 1] at 60 digits."""
    with mp.workdps(60):
        x, w = mp.gauss_quadrature(n, "legendre")
        return [(xi + 1) / 2 for xi in x], [wi / 2 for wi in w]


def defining_integrals(a: float, n: int) -> dict[str, mp.mpf]:
    """All 14 integrals of their definitions at 60 digits: composite Gauss-Legendre of ``n``
    nodes on each of ``8 + |a|`` equal pieces of [0, 1] (each piece turns by less than
    1 rad, where the rule's error for these trigonometric products is far below 1e-40),
    ``c, s, X, Y`` evaluated once per node for all 14."""
    pieces = 8 + int(abs(a))
    with mp.workdps(60):
        a_mp = mp.mpf(a)
        sa, ca = mp.sin(a_mp), mp.cos(a_mp)
        x, w = _gauss_legendre(n)
        out = {name: mp.mpf(0) for name in MOMENT_NAMES}
        for p in range(pieces):
            for xi, wi in zip(x, w, strict=True):
                u = (p + xi) / pieces
                c, s = mp.cos(a_mp * u), mp.sin(a_mp * u)
                v = {"c": c, "s": s, "X": (sa - s) / a_mp, "Y": (c - ca) / a_mp}
                for name in MOMENT_NAMES:
                    f = wi / pieces
                    for ch in name:
                        f *= v[ch]
                    out[name] += f
        return out


# around the series / closed-form switch at |a| = 1 and far from it
ANGLES = [1e-12, 1e-6, 0.01, 0.5, 1 - 1e-12, 1.0, 1 + 1e-12, 2.0, -3.3, 25.0]
# structural double zeros of s, cs, cX, sY next to multiples of pi and 2 pi
ANGLES += [np.pi + 1e-7, 2 * np.pi - 1e-6, 8 * np.pi + 1e-5]


@pytest.mark.parametrize("a", ANGLES)
@pytest.mark.slow
def test_moments_match_quadrature(a: float) -> None:
    ours = arc_moments(np.array([a]))
    refs, check = defining_integrals(a, 32), defining_integrals(a, 24)
    for name in MOMENT_NAMES:
        # the reference's own error: two rules agree far below the tolerance asked of ours
        assert abs(refs[name] - check[name]) <= 1e-25 * abs(refs[name]), name
        ref = float(refs[name])
        assert ours[name][0] == pytest.approx(ref, rel=5e-15, abs=1e-300), name


def test_moments_are_continuous_at_the_switch() -> None:
    a = np.array([np.nextafter(1.0, 0.0), 1.0])
    m = arc_moments(a)
    for name in MOMENT_NAMES:
        assert m[name][0] == pytest.approx(m[name][1], rel=4e-15), name


def test_series_is_exact_rational_expansion() -> None:
    # int_0^1 c^2 = (2a + sin 2a) / (4a) = 1 - a^2/3 + a^4/15 - 2 a^6/315 + ...
    from fractions import Fraction as F

    assert series_coefficients("cc", 7) == [F(1), 0, F(-1, 3), 0, F(1, 15), 0, F(-2, 315)]
    assert series_coefficients("XX", 3) == [F(1, 3), 0, F(-3, 20)]


def test_mixed_batch_uses_both_branches() -> None:
    a = np.array([[0.0, 0.2], [1.5, -40.0]])
    m = arc_moments(a)
    for name in MOMENT_NAMES:
        assert m[name].shape == (2, 2)
        for idx in np.ndindex(2, 2):
            one = arc_moments(np.array([a[idx]]))[name][0]
            assert m[name][idx] == pytest.approx(one, rel=1e-15, abs=0.0)

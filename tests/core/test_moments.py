"""The 14 arc moments against mpmath quadrature of their definitions."""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

from odokit.core._moments import MOMENT_NAMES, arc_moments, series_coefficients


def defining_integral(name: str, a: float) -> float:
    a_mp = mp.mpf(a)

    def f(u: mp.mpf) -> mp.mpf:
        c, s = mp.cos(a_mp * u), mp.sin(a_mp * u)
        x = (mp.sin(a_mp) - mp.sin(a_mp * u)) / a_mp
        y = (mp.cos(a_mp * u) - mp.cos(a_mp)) / a_mp
        v = {"c": c, "s": s, "X": x, "Y": y}
        out = mp.mpf(1)
        for ch in name:
            out *= v[ch]
        return out

    with mp.workdps(60):
        return float(mp.quad(f, mp.linspace(0, 1, 8 + int(abs(a)))))


# around the series / closed-form switch at |a| = 1 and far from it
ANGLES = [1e-12, 1e-6, 0.01, 0.5, 1 - 1e-12, 1.0, 1 + 1e-12, 2.0, -3.3, 25.0]
# structural double zeros of s, cs, cX, sY next to multiples of pi and 2 pi
ANGLES += [np.pi + 1e-7, 2 * np.pi - 1e-6, 8 * np.pi + 1e-5]


@pytest.mark.parametrize("a", ANGLES)
@pytest.mark.slow
def test_moments_match_quadrature(a: float) -> None:
    ours = arc_moments(np.array([a]))
    for name in MOMENT_NAMES:
        ref = defining_integral(name, a)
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

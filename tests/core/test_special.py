"""sinc and its derivative against mpmath around the series switch."""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

from odokit.core._special import dsinc, sinc

H = [0.0, 1e-300, 1e-8, 0.3, np.nextafter(1.0, 0), 1.0, 1.7, -25.0, 1e6]


@pytest.mark.parametrize("h", H)
def test_sinc(h: float) -> None:
    ref = 1.0 if h == 0 else float(mp.sin(mp.mpf(h)) / mp.mpf(h))
    assert float(sinc(np.array(h))) == pytest.approx(ref, rel=3e-16, abs=1e-300)


@pytest.mark.parametrize("h", H)
def test_dsinc(h: float) -> None:
    with mp.workdps(50):
        x = mp.mpf(h)
        ref = 0.0 if h == 0 else float((x * mp.cos(x) - mp.sin(x)) / x**2)
    assert float(dsinc(np.array(h))) == pytest.approx(ref, rel=1e-15, abs=1e-300)

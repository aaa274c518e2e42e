"""Elementary functions evaluated without cancellation near zero.

``sinc(h) = sin(h) / h`` and its derivative, accurate to a few ulp for every real ``h``
(including exactly 0), vectorized. Each switches between a Taylor series for
``|h| < 1`` and the closed form elsewhere; at the switch both agree to rounding.
"""

from __future__ import annotations

import math

import numpy as np

from odokit.core.checks import FloatArray

__all__ = ["dsinc", "sinc"]

_SWITCH = 1.0
# Taylor coefficients in h**2 (|h| < 1: the first omitted term is below 1e-19).
SINC_COEFFICIENTS = np.array([(-1.0) ** n / math.factorial(2 * n + 1) for n in range(11)])
# d/dh sinc(h) = sum_{n>=1} (-1)^n 2n h^(2n-1) / (2n+1)!  = h * sum_m c_m h^(2m)
_DSINC_C = np.array(
    [(-1.0) ** (m + 1) * 2 * (m + 1) / math.factorial(2 * m + 3) for m in range(11)]
)


def _horner(coef: FloatArray, x: FloatArray) -> FloatArray:
    out = np.full_like(x, coef[-1])
    for c in coef[-2::-1]:
        out = out * x + c
    return out


def sinc(h: FloatArray) -> FloatArray:
    """``sin(h) / h`` (unnormalised), 1 at ``h = 0``.

    >>> float(sinc(np.array(0.0)))
    1.0
    """
    h = np.asarray(h, dtype=np.float64)
    small = np.abs(h) < _SWITCH
    out = np.empty_like(h)
    hs = h[small]
    out[small] = _horner(SINC_COEFFICIENTS, hs * hs)
    hl = h[~small]
    out[~small] = np.sin(hl) / hl
    return out


def dsinc(h: FloatArray) -> FloatArray:
    """Derivative of :func:`sinc`: ``(h cos h - sin h) / h**2``, 0 at ``h = 0``.

    >>> abs(float(dsinc(np.array(0.0))))
    0.0
    """
    h = np.asarray(h, dtype=np.float64)
    small = np.abs(h) < _SWITCH
    out = np.empty_like(h)
    hs = h[small]
    out[small] = hs * _horner(_DSINC_C, hs * hs)
    hl = h[~small]
    out[~small] = (hl * np.cos(hl) - np.sin(hl)) / (hl * hl)
    return out

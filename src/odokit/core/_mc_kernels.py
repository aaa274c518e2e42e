"""Compiled partition integrator of the Monte Carlo (optional: needs numba).

The same arithmetic as :func:`odokit.core.montecarlo._integrate_block_numpy`, run by run and
partition by partition, without the temporaries.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from odokit._validation import FloatArray
from odokit.core._special import SINC_COEFFICIENTS

__all__ = ["integrate_block"]


@njit(cache=True)
def _block(state, z, dl, dr, sl, sr, b, sinc_c):  # type: ignore[no-untyped-def]
    nc = sinc_c.shape[0]
    for i in range(z.shape[0]):
        x, y, th = state[i, 0], state[i, 1], state[i, 2]
        for j in range(z.shape[1]):
            left = dl + sl * z[i, j, 0]
            right = dr + sr * z[i, j, 1]
            ds = 0.5 * (left + right)
            a = (right - left) / b
            h = 0.5 * a
            if abs(h) < 1.0:
                h2 = h * h
                sh = sinc_c[nc - 1]
                for t in range(nc - 2, -1, -1):
                    sh = sh * h2 + sinc_c[t]
            else:
                sh = np.sin(h) / h
            chord = ds * sh
            phi = th + h
            x += chord * np.cos(phi)
            y += chord * np.sin(phi)
            th += a
        state[i, 0] = x
        state[i, 1] = y
        state[i, 2] = th


def integrate_block(
    state: FloatArray, z: FloatArray, dl: float, dr: float, sl: float, sr: float, b: float
) -> None:
    """Advance ``state`` (runs, 3) through the partitions of ``z`` (runs, nb, 2), in place."""
    _block(state, z, dl, dr, sl, sr, b, SINC_COEFFICIENTS)

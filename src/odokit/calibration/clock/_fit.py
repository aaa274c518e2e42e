"""Least squares and standard errors of :mod:`odokit.calibration.clock` (private).

The conventions, the model and the standard errors are those of the clock module's
docstring. A *channel* is one cumulative odometry signal ``q`` known at the encoder rows
and linear in encoder time between them (the heading, rad, or the distance travelled, m)
with the GT's changes ``g`` of the same quantity over windows of ``lag`` rows; its
residuals are ``g_i - k * (q(tau_{i + lag}) - q(tau_i))`` with a free scale ``k``. The
parameters are ``x = (offset, rate, k_0, ..., k_{C-1})`` over the ``C`` channels fitted;
each channel's residuals are divided by its residual scale ``sigma_c`` (s, their rms at
the previous estimate) so that the channels, in different units, are weighted by their
own noise.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from odokit.core.checks import FloatArray

__all__ = ["Channels", "fit_channels", "grid_offset", "sandwich_se"]

GRID_STEP = 0.005  # s, of the coarse offset search
MARGIN = 0.05  # s, by which the refinement may move the offset before the windows change
IndexArray = NDArray[np.intp]


class Channels:
    """Windowed GT and odometry changes of one run's channels.

    Parameters
    ----------
    t : ndarray, shape (N + 1,)
        Encoder row times, s (strictly increasing).
    g : ndarray, shape (C, N + 1 - lag)
        GT changes of each channel over the windows starting at each row.
    q : ndarray, shape (C, N + 1)
        Cumulative odometry signal of each channel at the encoder rows.
    lag : int
        Rows per window.
    """

    def __init__(self, t: FloatArray, g: FloatArray, q: FloatArray, lag: int):
        self.t, self.lag = t, lag
        self.g, self.q = np.atleast_2d(g), np.atleast_2d(q)
        self.rates = np.diff(self.q, axis=1) / np.diff(t)  # per cycle, unit/s
        self.starts = np.arange(t.size - lag)

    @property
    def size(self) -> int:
        """Number of channels ``C``."""
        return int(self.q.shape[0])

    def windows(self, lo: float, hi: float, rate: float) -> IndexArray:
        """Start rows of the windows inside the encoder span for offsets in [lo, hi]."""
        t, t0, s = self.t, self.t[0], self.starts
        first = t[s] + lo + rate * (t[s] - t0)
        last = t[s + self.lag] + hi + rate * (t[s + self.lag] - t0)
        out: IndexArray = s[(first >= t0) & (last <= t[-1])]
        return out

    def shifted(self, offset: float, rate: float, idx: IndexArray) -> tuple[FloatArray, ...]:
        """Each channel's odometry signal, shape (C, len(idx)), and its rate at the
        encoder times of GT rows ``idx``."""
        t = self.t
        tau = t[idx] + offset + rate * (t[idx] - t[0])
        seg = np.clip(np.searchsorted(t, tau, side="right"), 1, t.size - 1) - 1
        return self._signal(tau), self.rates[:, seg]

    def _signal(self, tau: FloatArray) -> FloatArray:
        return np.stack([np.interp(tau, self.t, qc) for qc in self.q])

    def residual_only(self, x: FloatArray, s: IndexArray) -> FloatArray:
        """The residuals of :meth:`residual` without the Jacobian (the same numbers)."""
        t = self.t
        e = s + self.lag
        q0 = self._signal(t[s] + x[0] + x[1] * (t[s] - t[0]))
        q1 = self._signal(t[e] + x[0] + x[1] * (t[e] - t[0]))
        out: FloatArray = self.g[:, s] - x[2:, None] * (q1 - q0)
        return out

    def residual(self, x: FloatArray, s: IndexArray) -> tuple[FloatArray, FloatArray]:
        """Unweighted residuals of windows ``s`` at ``x``, shape (C, m), and their
        Jacobian, shape (C, m, 2 + C)."""
        e = s + self.lag
        q0, w0 = self.shifted(x[0], x[1], s)
        q1, w1 = self.shifted(x[0], x[1], e)
        d = q1 - q0
        k = x[2:, None]
        t0 = self.t[0]
        c, m = d.shape
        jac = np.zeros((c, m, 2 + c))
        jac[:, :, 0] = -k * (w1 - w0)
        jac[:, :, 1] = -k * (w1 * (self.t[e] - t0) - w0 * (self.t[s] - t0))
        for j in range(c):
            jac[j, :, 2 + j] = -d[j]
        return self.g[:, s] - k * d, jac


def grid_offset(ch: Channels, max_offset: float, s: IndexArray) -> tuple[float, FloatArray]:
    """The offset (rate 0) on a grid of step ``GRID_STEP`` minimising the channels' summed
    residual sums of squares, each divided by its least over the grid; and the channels'
    scales there (linear least squares) and residual rms, shape (2, C)."""
    offsets = np.linspace(-max_offset, max_offset, 2 * round(max_offset / GRID_STEP) + 1)
    g = ch.g[:, s]
    gg = np.sum(g * g, axis=1)
    # every offset at once: the same interpolation and sums as offset by offset
    t = ch.t
    lo, hi = t[s] + offsets[:, None], t[s + ch.lag] + offsets[:, None]
    d = np.stack([np.interp(hi, t, qc) - np.interp(lo, t, qc) for qc in ch.q], axis=1)
    dd, gd = np.sum(d * d, axis=2), np.sum(g * d, axis=2)  # (offsets, C)
    ok = dd > 0.0
    scale = np.ones((offsets.size, ch.size))
    ssr = np.full((offsets.size, ch.size), np.inf)
    scale[ok] = gd[ok] / dd[ok]
    ssr[ok] = gg[np.nonzero(ok)[1]] - scale[ok] * gd[ok]
    least = np.maximum(np.min(ssr, axis=0), 1e-300)
    best = int(np.argmin(np.sum(ssr / least, axis=1)))
    rms = np.sqrt(np.maximum(ssr[best], least) / max(s.size, 1))
    return float(offsets[best]), np.stack([scale[best], rms])


def _least_squares(
    ch: Channels, x0: FloatArray, free: list[int], sigma: FloatArray
) -> tuple[FloatArray, IndexArray]:
    """Weighted least squares from ``x0`` over the ``free`` parameters, the windows
    updated until they stay inside the encoder span at the estimate."""
    x = x0.copy()
    s = ch.windows(x[0] - MARGIN, x[0] + MARGIN, x[1])
    w = 1.0 / sigma[:, None]
    for _ in range(4):

        def fun(z: FloatArray, s: IndexArray = s) -> FloatArray:
            full = x.copy()
            full[free] = z
            out: FloatArray = (ch.residual_only(full, s) * w).ravel()
            return out

        def jac(z: FloatArray, s: IndexArray = s) -> FloatArray:
            full = x.copy()
            full[free] = z
            j = ch.residual(full, s)[1] * w[:, :, None]
            out: FloatArray = j.reshape(-1, j.shape[-1])[:, free]
            return out

        sol = least_squares(
            fun, x[free], jac=jac, method="lm", x_scale="jac", xtol=1e-14, ftol=1e-14, gtol=1e-14
        )
        x[free] = sol.x
        new = ch.windows(x[0], x[0], x[1])
        if new.size == s.size and np.array_equal(new, s):
            break
        s = new
    return x, s


def fit_channels(
    ch: Channels, x0: FloatArray, fit_rate: bool, sigma: FloatArray, passes: int = 3
) -> tuple[FloatArray, IndexArray, FloatArray]:
    """Weighted least squares of ``x = (offset, rate, k_0, ...)`` from ``x0``, each
    channel's weight ``1 / sigma_c`` re-estimated from its residual rms after each of
    ``passes`` fits; returns the estimate, its windows and the final ``sigma``."""
    free = [0, 1, *range(2, 2 + ch.size)] if fit_rate else [0, *range(2, 2 + ch.size)]
    x, s = x0.copy(), ch.windows(x0[0], x0[0], x0[1])
    sigma = np.asarray(sigma, dtype=np.float64).copy()
    for _ in range(passes):
        x, s = _least_squares(ch, x, free, sigma)
        rms = np.sqrt(np.mean(ch.residual_only(x, s) ** 2, axis=1))
        sigma = np.where(rms > 0.0, rms, np.maximum(sigma, 1e-300))
    return x, s, sigma


def sandwich_se(jac: FloatArray, res: FloatArray, lag: int, block: int) -> FloatArray:
    """Standard errors of weighted least-squares parameters: the larger of the stationary
    and the block sandwich estimates (clock module docstring); infinite when ``J^T J`` is
    singular.

    Parameters
    ----------
    jac : ndarray, shape (C, m, p)
        Weighted Jacobian of each channel's residuals over the ``m`` windows.
    res : ndarray, shape (C, m)
        Weighted residuals.
    lag, block : int
        Order of the residuals' moving average; windows per block.

    Returns
    -------
    ndarray, shape (p,)
    """
    c, n, p = jac.shape
    flat = jac.reshape(-1, p)
    w, v = np.linalg.eigh(flat.T @ flat)
    if w[0] <= 1e-12 * max(w[-1], 1e-300):
        return np.full(p, np.inf)
    a_inv = (v / w) @ v.T
    # stationary: auto- and cross-covariances of the channels' residuals to lag ``lag``
    meat = np.zeros((p, p))
    for h in range(min(lag, n - 1) + 1):
        for i in range(c):
            for j in range(c):
                m = jac[i, : n - h].T @ jac[j, h:] * (float(res[i, : n - h] @ res[j, h:]) / n)
                meat += m if h == 0 else m + m.T
    nn = c * n
    var = np.diag(a_inv @ meat @ a_inv) * nn / max(nn - p, 1)
    # blocks: each window's scores, summed over channels and contiguous blocks
    score = np.sum(jac * res[:, :, None], axis=0)
    nb = max(1, n // block)
    sums = np.array([b.sum(axis=0) for b in np.array_split(score, nb)])
    var_b = np.diag(a_inv @ (sums.T @ sums) @ a_inv) * nb / max(nb - p, 1)
    out: FloatArray = np.sqrt(np.maximum(var, var_b))
    return out

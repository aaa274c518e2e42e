"""Compiled Monte Carlo runs (optional: needs numba).

The same arithmetic as :func:`odokit.core.montecarlo._integrate_block_numpy`, run by run and
partition by partition, with the normals drawn inside the compiled loop from each run's own
``numpy.random.Generator`` (numba implements ``Generator.standard_normal`` with numpy's
algorithm on the same bit generator, so the streams are numpy's, draw for draw, and the
generator's state advances as if numpy had drawn them). No buffer of normals is written
and read back, so a run costs its draws and its arcs and nothing else. With a nonzero
:class:`~odokit.core.error_model.SlipNoise` each partition draws two more normals, the slip
errors ``e_s`` and ``e_th`` (:func:`_run_slip`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from odokit.core._special import SINC_COEFFICIENTS
from odokit.core.checks import FloatArray

__all__ = ["integrate_runs"]


@njit(cache=True, inline="always")
def _arc(x, y, th, left, right, b, sinc_c):  # type: ignore[no-untyped-def]
    """The pose after one exact arc of wheel moves ``left``, ``right`` (as
    :func:`odokit.core.kinematics.arc_step`; ``sinc_c`` the series of sin(h)/h)."""
    nc = sinc_c.shape[0]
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
    return x + chord * np.cos(phi), y + chord * np.sin(phi), th + a


@njit(cache=True)
def _run(g, state, dl, dr, sl, sr, partitions, b, sinc_c):  # type: ignore[no-untyped-def]
    """One run through every move's partitions: (left, right) normals, then the arc."""
    x, y, th = state[0], state[1], state[2]
    for k in range(dl.shape[0]):
        for _ in range(partitions):
            left = dl[k] + sl[k] * g.standard_normal()
            right = dr[k] + sr[k] * g.standard_normal()
            x, y, th = _arc(x, y, th, left, right, b, sinc_c)
    state[0] = x
    state[1] = y
    state[2] = th


@njit(cache=True)
def _run_slip(g, state, dl, dr, sl, sr, ss, st, partitions, b, sinc_c):  # type: ignore[no-untyped-def]
    """As :func:`_run` with the slip errors: (left, right, e_s, e_th) normals per partition,
    ``e_L = e_s - B e_th / 2``, ``e_R = e_s + B e_th / 2``."""
    x, y, th = state[0], state[1], state[2]
    for k in range(dl.shape[0]):
        for _ in range(partitions):
            left = dl[k] + sl[k] * g.standard_normal()
            right = dr[k] + sr[k] * g.standard_normal()
            e_s = ss[k] * g.standard_normal()
            half = (0.5 * b * st[k]) * g.standard_normal()
            x, y, th = _arc(x, y, th, left + (e_s - half), right + (e_s + half), b, sinc_c)
    state[0] = x
    state[1] = y
    state[2] = th


def integrate_runs(
    gens: list[np.random.Generator],
    state: FloatArray,
    dl: FloatArray,
    dr: FloatArray,
    sl: FloatArray,
    sr: FloatArray,
    partitions: int,
    b: float,
    slip: tuple[FloatArray, FloatArray] | None = None,
) -> None:
    """Advance ``state`` (runs, 3) in place through all moves, run ``i`` drawing from
    ``gens[i]``; per move ``k``: partition distances ``dl[k], dr[k]`` and standard
    deviations ``sl[k], sr[k]``, and with ``slip`` those of ``e_s``, ``e_th``."""
    if slip is not None:
        ss, st = slip
        for i, g in enumerate(gens):
            _run_slip(g, state[i], dl, dr, sl, sr, ss, st, partitions, b, SINC_COEFFICIENTS)
        return
    for i, g in enumerate(gens):
        _run(g, state[i], dl, dr, sl, sr, partitions, b, SINC_COEFFICIENTS)

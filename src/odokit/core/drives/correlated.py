"""Reading errors correlated between samples: a drifting gyro bias, a compass's level error.

:func:`~odokit.core.drives.propagate` (eq. P2) assumes reading errors white between
samples. Two heading sensors break that, and :class:`~odokit.core.drives.base.DriveNoise`'s
``correlated_cov`` hook adds their first-order pose covariance, computed here; the Monte
Carlo draws them through ``draw_correlated``. Notation as in
:mod:`~odokit.core.drives.propagation`: ``p_k`` the pose after sample ``k``, ``L_k`` the
step Jacobian (B2), ``T(d)`` Kelly's transition matrix. A unit error in the heading
channel's reading of sample ``k`` moves the pose after it by ``l_k = L_k J_k[:, c]`` (``J``
the motion Jacobian, ``c`` the channel), and the pose after sample ``n >= k`` by::

    a_k(n) = T(p_n - p_k) l_k = l_k + l_k[2] (-(y_n - y_k), x_n - x_k, 0)           (C1)

(``l_k[2] = J_k[2, c]``, since turn moves theta one for one).

A random-walk gyro bias (bias instability)
------------------------------------------
The rate error ``b(t)`` (reading units per second) is a Wiener process of density ``q``
(rad^2/s^3), ``b(0) = 0`` (a known start bias is the drive's ``gyro_bias``; its
uncertainty a parameter covariance). Sample ``k`` (``t_{k-1}`` to ``t_k``, ``tau_k``) has
the reading error ``beta_k = int_k b dt``; these are correlated between all samples:
``cov(beta_j, beta_k) = q tau_k (t_j^2 - t_{j-1}^2) / 2`` for ``j < k`` and
``q (t_{k-1} tau_k^2 + tau_k^3 / 3)`` for ``j = k`` (``int int min(s, t)``). Writing
``a_k(n) = g_k + l_k[2] e_n`` with ``g_k = l_k + l_k[2] (y_k, -x_k, 0)`` and
``e_n = (-y_n, x_n, 0)``, and ``H(s) = int_0^s (g, l[2]) dt`` (4-vector, piecewise
linear), ``E_n = [I_3 | e_n]`` (3 x 4), the pose error is, with ``dW`` the bias's
increments (``b(t) = int_0^t dW``, exchange the order of integration)::

    dp_n = sum_k a_k(n) int_k b dt = int_0^{t_n} E_n (H_n - H(s)) dW(s)             (C2)

so that::

    P_n = q E_n K_n E_n^T,  K_n = H_n H_n^T t_n - H_n I1_n^T - I1_n H_n^T + I2_n    (C3)

with the running integrals ``I1 = int H ds``, ``I2 = int H H^T ds``, each sample adding,
for ``H`` from ``H_a`` with slope ``h_k = (g_k, l_k[2])`` over ``tau``::

    int H = H_a tau + h tau^2 / 2,   int H H^T = H_a H_a^T tau
                                     + (H_a h^T + h H_a^T) tau^2 / 2 + h h^T tau^3 / 3  (C4)

Exact for the continuous random walk (the within-sample part included), first order in
the pose. Like eq. P2's sums, (C3) taken from the origin cancels far from it; it is
evaluated in chunks of :data:`_CHUNK` samples, each from its own start point ``m``: the
pose error and the bias there, ``z_m = (dp_m, b(t_m))`` (4 x 4 covariance ``Z_m``), carry
on as::

    z_n = A_n z_m + new_n,   A_n = [[T(p_n - p_m), E_n H_n], [0, 1]]                  (C5)

(``E_n H_n = sum_k a_k(n) tau_k``: the start bias integrated), ``new_n`` the chunk's own
(C3) with ``cov(dp_n, b_n - b_m) = q E_n (H_n t_n - I1_n)`` and ``var = q t_n``, all
relative to the chunk's start. Checked against the explicit double sum with
``cov(beta_j, beta_k)`` above and against a Monte Carlo (``tests/core/test_drive_gyro.py``).

A level reading's white error (a compass)
-----------------------------------------
A compass reads the heading itself: reading ``k`` (``k = 1..N``, the heading after sample
``k``; reading 0 is ``pose0``'s, its error a persisting offset in ``cov0``) has a white
error ``e_k`` of variance ``v_k``; a drive whose readings are the heading's increments sees
the increment errors ``e_k - e_{k-1}`` (``e_0 = 0``), correlated between neighbours.
Summation by parts with ``l_k[2] = 1``::

    dp_n = sum_{k<n} D_k e_k + l_n e_n,   D_k = T(p_{k+1} - p_k) l_k - l_{k+1}         (C6)

``D_k[2] = 0``, so ``T`` leaves ``D_k`` unchanged: the errors do not accumulate through the
heading (Kelly's direct heading, section 3.1, ``Phi = I``), and::

    P_n = sum_{k<n} v_k D_k D_k^T + v_n l_n l_n^T                                      (C7)

a running sum; the heading's variance is ``v_n``, one reading's.

The same errors over windows (a calibration's relative poses)
-------------------------------------------------------------
The relative pose over a window ``(a, b]`` (samples ``a + 1..b``, in the frame of pose
``a``) is a function of the window's increments only, whose errors are ``e_k - e_{k-1}``
for ``k = a + 1..b``: readings ``a..b``. With ``A_a = diag(R(theta_a)^T, 1)``, its error is
``A_a (dp_b - T(p_b - p_a) dp_a)``, and (C6) in it (``T D_k = D_k``) leaves::

    drel_ab = A_a (l_b e_b + sum_{a<k<b} D_k e_k - m_a e_a),
    m_a = T(p_b - p_{a+1}) l_{a+1}                                                     (C8)

(the heading's error ``e_b - e_a``: two readings, not the none of eq. P2's difference).
Windows share no reading but their boundary's: window ``(a, b]`` and the next ``(b, c]``
share ``e_b`` only, and::

    Cov(drel_ab) = A_a (v_b l_b l_b^T + sum_{a<k<b} v_k D_k D_k^T + v_a m_a m_a^T) A_a^T
    Cov(drel_ab, drel_bc) = -v_b A_a l_b m_b^T A_b^T,  m_b = T(p_c - p_{b+1}) l_{b+1}  (C9)

windows further apart being independent; ``v_0 = 0`` (reading 0's error is ``cov0``'s, a
persisting offset, as in (C6)). Checked against a Monte Carlo of windows
(``tests/calibration/test_drive_fit.py``).
"""

from __future__ import annotations

import numpy as np

from odokit.core import _sym
from odokit.core.checks import FloatArray

__all__ = [
    "draw_level_errors",
    "draw_random_walk",
    "level_error_cov",
    "level_window_cov",
    "random_walk_cov",
]

_CHUNK = 8192
"""Samples per chunk of (C5), as propagate's: against chunks of 32 samples the result differs
by 7e-13 of the covariance's scale (5e-13 with 4096, whose chunks took 15 % more time)."""


_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))  # the six components' (i, j)
_FULL = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])  # a 3 x 3 matrix's entries from the six


def _chunk_cov(
    ell: FloatArray, tau: FloatArray, rel: FloatArray, q: float
) -> tuple[_sym.Sym, FloatArray, FloatArray, FloatArray]:
    """Eq. C3 within one chunk from its start (time 0; ``ell`` (n, 3), ``rel`` (2, n) the
    positions after each sample relative to the start): the chunk's own pose covariance
    (six components, (n,) each), its covariance with the bias increment (3, n), that
    variance (n,) and the start bias's column ``E_n H_n`` (3, n) of (C5).

    ``H``'s third and fourth components are equal (both integrate ``l[2]``), so ``H`` is
    kept as ``(G_x, G_y, Lambda)`` and ``E_n`` acts on it as ``T(p_n - p_m)``: ``K`` has
    six entries and ``E K E^T`` is :func:`odokit.core._sym.transition`. With ``P`` the
    increment of ``I1`` and ``Q = H_a tau^2 / 2 + h tau^3 / 3``, (C4)'s increment of
    ``I2[i, j]`` is ``H_a[i] P[j] + h[i] Q[j]``, and (C3) is ``H (H t - I1)^T - I1 H^T +
    I2`` (``c = H t - I1`` serves the cross covariance too)."""
    eta = ell.T.copy()
    eta[0] += ell[:, 2] * rel[1]  # g_k = l_k + l_k[2] (y_k, -x_k, 0)   (C2)
    eta[1] -= ell[:, 2] * rel[0]
    step = eta * tau
    h = np.cumsum(step, axis=1)
    ha = h - step
    t = np.cumsum(tau)
    t2 = tau * tau / 2.0
    t3 = t2 * tau * (2.0 / 3.0)
    inc1 = ha * tau + eta * t2  # (C4)
    inc2 = ha * t2 + eta * t3
    i1 = np.cumsum(inc1, axis=1)
    c = h * t - i1  # int (H_n - H) ds, for cov(dp_n, b_n - b_m)
    k = []
    for i, j in _PAIRS:
        i2 = np.cumsum(ha[i] * inc1[j] + eta[i] * inc2[j])  # (C4)
        k.append(q * (h[i] * c[j] - i1[i] * h[j] + i2))  # (C3)
    pose = _sym.transition(tuple(k), rel[0], rel[1])
    ex, ey = -rel[1], rel[0]
    cross = np.stack((c[0] + ex * c[2], c[1] + ey * c[2], c[2]))
    col = np.stack((h[0] + ex * h[2], h[1] + ey * h[2], h[2]))  # E_n H_n   (C5)
    return pose, q * cross, q * t, col


def random_walk_cov(ell: FloatArray, dt: FloatArray, poses: FloatArray, q: float) -> FloatArray:
    """Pose covariance (N + 1, 3, 3) of a random-walk rate error of density ``q`` in a
    heading channel whose unit reading error moves the pose after sample ``k`` by
    ``ell[k]`` (N, 3), samples lasting ``dt`` (N,) (eqs. C1-C5)."""
    n = dt.shape[0]
    full = np.empty((n + 1, 3, 3))
    full[0] = 0.0
    flat = full.reshape(n + 1, 9)
    z = np.zeros((4, 4))  # joint covariance of (dp, b) at the chunk's start
    for k0 in range(0, n, _CHUNK):
        k1 = min(k0 + _CHUNK, n)
        rel = np.ascontiguousarray((poses[k0 + 1 : k1 + 1, :2] - poses[k0, :2]).T)
        pose, cross, var, c = _chunk_cov(ell[k0:k1], dt[k0:k1], rel, q)
        # A_n z A_n^T, A_n = [[T_n, c_n], [0, 1]]: T Z T^T + v c^T + c v^T with
        # v = T z[:3, 3] + z_bb c / 2   (C5)
        zs = _sym.from_matrix(z[:3, :3])
        tz = _sym.transition(zs, rel[0], rel[1])
        zb, zbb = z[:3, 3], z[3, 3]
        v = (
            zb[0] - rel[1] * zb[2] + (0.5 * zbb) * c[0],
            zb[1] + rel[0] * zb[2] + (0.5 * zbb) * c[1],
            zb[2] + (0.5 * zbb) * c[2],
        )
        packed = np.empty((6, k1 - k0))
        for m, (i, j) in enumerate(_PAIRS):
            packed[m] = tz[m] + v[i] * c[j] + c[i] * v[j] + pose[m]
        flat[k0 + 1 : k1 + 1] = packed[_FULL].T
        last = np.empty((4, 4))
        last[:3, :3] = full[k1]
        last[:3, 3] = last[3, :3] = [
            v[i][-1] + 0.5 * zbb * c[i, -1] + cross[i, -1] for i in range(3)
        ]
        last[3, 3] = zbb + var[-1]
        z = last
    return full


def draw_random_walk(dt: FloatArray, q: float, rng: np.random.Generator, runs: int) -> FloatArray:
    """Reading errors ``beta_k = int_k b dt`` of ``runs`` random-walk biases (runs, N):
    per sample the bias increment ``w`` and the within-sample integral ``eps`` of its
    Wiener path, jointly normal with covariance ``q [[tau, tau^2/2], [tau^2/2, tau^3/3]]``;
    ``beta_k = b(t_{k-1}) tau_k + eps_k``."""
    n = dt.shape[0]
    z = rng.standard_normal((2, runs, n))
    w = np.sqrt(q * dt) * z[0]
    # eps = w tau / 2 + an independent part of variance q tau^3 / 12
    eps = 0.5 * dt * w + np.sqrt(q * dt**3 / 12.0) * z[1]
    before = np.cumsum(w, axis=1) - w
    out: FloatArray = before * dt + eps
    return out


def level_error_cov(ell: FloatArray, poses: FloatArray, var: FloatArray) -> FloatArray:
    """Pose covariance (N + 1, 3, 3) of white errors of variance ``var`` (N,) on a level
    reading (readings 1..N) seen through its increments, ``ell`` (N, 3) with
    ``ell[:, 2] = 1`` (eqs. C6-C7), chunk by chunk (the running sum carried over)."""
    n = ell.shape[0]
    full = np.empty((n + 1, 3, 3))
    full[0] = 0.0
    flat = full.reshape(n + 1, 9)
    run = np.zeros(3)  # (C7)'s sum over the samples before the chunk: xx, xy, yy
    for k0 in range(0, n, _CHUNK):
        k1 = min(k0 + _CHUNK, n)
        e = min(k1, n - 1)  # D_k for k0 <= k < e: D_k reaches the poses after k + 1
        step = poses[k0 + 2 : e + 2, :2] - poses[k0 + 1 : e + 1, :2]
        dx = ell[k0:e, 0] - step[:, 1] - ell[k0 + 1 : e + 1, 0]  # (C6), D_k[2] = 0
        dy = ell[k0:e, 1] + step[:, 0] - ell[k0 + 1 : e + 1, 1]
        v = var[k0:e]
        packed = np.zeros((6, k1 - k0))
        for i, (m, (p, q)) in enumerate(((0, (dx, dx)), (1, (dx, dy)), (3, (dy, dy)))):
            packed[m, 0] = run[i]
            if e > k0:
                inc = v * p * q
                inc[0] += run[i]
                np.cumsum(inc, out=inc)  # (C7)
                packed[m, 1:] = inc[: k1 - k0 - 1]
                run[i] = inc[-1]
        lv = ell[k0:k1].T
        for m, (i, j) in enumerate(_PAIRS):
            packed[m] += var[k0:k1] * lv[i] * lv[j]
        flat[k0 + 1 : k1 + 1] = packed[_FULL].T
    return full


def draw_level_errors(var: FloatArray, rng: np.random.Generator, runs: int) -> FloatArray:
    """Increment errors ``e_k - e_{k-1}`` of white level errors (``e_0 = 0``), (runs, N)."""
    e = np.sqrt(var) * rng.standard_normal((runs, var.shape[0]))
    out: FloatArray = np.diff(e, axis=1, prepend=0.0)
    return out


def _start_frames(theta: FloatArray) -> FloatArray:
    """``A = diag(R(theta)^T, 1)``, shape (..., 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros((*np.shape(theta), 3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, s, -s, c
    out[..., 2, 2] = 1.0
    return out


def level_window_cov(
    ell: FloatArray, poses: FloatArray, var: FloatArray, bounds: np.ndarray
) -> tuple[FloatArray, FloatArray]:
    """Covariance of the relative poses over the windows ``(bounds[i], bounds[i + 1]]``
    (each in its start's frame) under white level errors of variance ``var`` (N,) seen
    through their increments (``ell`` (N, 3), ``ell[:, 2] = 1``, as for
    :func:`level_error_cov`): each window's (W, 3, 3) and each with the next (W - 1, 3, 3)
    (eqs. C8-C9)."""
    n = ell.shape[0]
    lk = np.vstack((np.zeros(3), ell))  # lk[k] = l_k, sample k = 1..N
    v = np.concatenate(([0.0], var))  # v_0 = 0: reading 0 is pose0's   (C9)
    step = poses[2:, :2] - poses[1:-1, :2]  # p_{k+1} - p_k, k = 1..N-1
    d = np.zeros((n + 1, 2))  # D_k, k = 1..N-1 (its heading 0)   (C6)
    d[1:n, 0] = lk[1:n, 0] - step[:, 1] - lk[2:, 0]
    d[1:n, 1] = lk[1:n, 1] + step[:, 0] - lk[2:, 1]
    dd = v[:, None, None] * d[:, :, None] * d[:, None, :]
    run = np.concatenate((np.zeros((1, 2, 2)), np.cumsum(dd, axis=0)))  # run[k]: D_j, j < k
    a, b = np.asarray(bounds[:-1]), np.asarray(bounds[1:])
    own = np.zeros((a.size, 3, 3))
    own[:, :2, :2] = run[b] - run[a + 1]  # sum over a < k < b   (C9)
    m = lk[a + 1].copy()  # m_a = T(p_b - p_{a+1}) l_{a+1}   (C8)
    rel = poses[b, :2] - poses[a + 1, :2]
    m[:, 0] -= rel[:, 1]
    m[:, 1] += rel[:, 0]
    lb = lk[b]
    own += v[b, None, None] * lb[:, :, None] * lb[:, None, :]
    own += v[a, None, None] * m[:, :, None] * m[:, None, :]  # (C9)
    frame = _start_frames(poses[a, 2])
    own = frame @ own @ np.swapaxes(frame, 1, 2)
    cross = -v[b[:-1], None, None] * lb[:-1, :, None] * m[1:, None, :]  # (C9)
    cross = frame[:-1] @ cross @ np.swapaxes(frame[1:], 1, 2)
    return 0.5 * (own + np.swapaxes(own, 1, 2)), cross

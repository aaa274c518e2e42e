"""Independent references for the tests (no odokit code inside).

* :func:`kelly_fine_step` integrates Kelly's eq. 9 (the convolution integral) along a path
  of constant-curvature segments by composite Gauss-Legendre quadrature, the positions
  themselves obtained by quadrature of ``ds (cos theta, sin theta)``.
* :func:`eq25_mp` / :func:`line_mp` evaluate Chong & Kleeman's printed eq. 25 and eq. 27
  in arbitrary precision (mpmath), where eq. 25's cancellation near ``L = R`` is harmless.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_GL_X = 0.5 * (_GL_X + 1.0)  # on [0, 1]
_GL_W = 0.5 * _GL_W


def _transition(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    t = np.zeros((*dx.shape, 3, 3))
    t[..., 0, 0] = t[..., 1, 1] = t[..., 2, 2] = 1.0
    t[..., 0, 2] = -dy
    t[..., 1, 2] = dx
    return t


def kelly_fine_step(
    moves: np.ndarray,
    wheel_base: float,
    k_left: float,
    k_right: float,
    pose0: np.ndarray,
    cov0: np.ndarray,
    panels: int = 200,
) -> tuple[np.ndarray, np.ndarray]:
    """End pose and covariance of a path of moves ``(L, R)`` by fine-step quadrature."""
    b = wheel_base
    x, y, th = (float(v) for v in pose0)
    nodes_p, nodes_c, nodes_s, nodes_q = [], [], [], []
    edges = np.linspace(0.0, 1.0, panels + 1)
    for left, right in moves:
        ds = 0.5 * (left + right)
        a = (right - left) / b
        ql, qr = k_left**2 * abs(left), k_right**2 * abs(right)
        # input density of (distance, heading) errors per unit fraction of the move
        q = np.array(
            [[(ql + qr) / 4, (qr - ql) / (2 * b)], [(qr - ql) / (2 * b), (ql + qr) / b**2]]
        )
        lo = edges[:-1, None]
        width = np.diff(edges)[:, None]
        u = lo + width * _GL_X[None, :]  # (panels, 8) nodes
        # position at each node: integral of ds (cos, sin)(theta0 + a w) from 0 to u
        full = ds * width[:, 0] * (np.exp(1j * (th + a * (lo + width * _GL_X[None, :]))) @ _GL_W)
        start = np.concatenate(([0.0], np.cumsum(full)[:-1]))
        part = (u - lo)[..., None] * _GL_X  # (panels, 8, 8) sub-nodes in [lo, u]
        sub = ds * (u - lo) * (np.exp(1j * (th + a * (lo[..., None] + part))) @ _GL_W)
        z = complex(x, y) + start[:, None] + sub
        nodes_p.append(z.ravel())
        theta = th + a * u
        nodes_c.append(np.cos(theta).ravel())
        nodes_s.append(np.sin(theta).ravel())
        nodes_q.append(
            np.broadcast_to(q * 1.0, (z.size, 2, 2)) * (width * _GL_W).ravel()[:, None, None]
        )
        end = complex(x, y) + np.sum(full)
        x, y, th = end.real, end.imag, th + a
    p = np.concatenate(nodes_p)
    c = np.concatenate(nodes_c)
    s = np.concatenate(nodes_s)
    qw = np.concatenate(nodes_q)
    g = np.zeros((p.size, 3, 2))
    g[:, 0, 0] = c
    g[:, 1, 0] = s
    g[:, 2, 1] = 1.0
    phi = _transition(x - p.real, y - p.imag) @ g  # Kelly's input transition matrix
    cov = np.einsum("nij,njk,nlk->il", phi, qw, phi)
    t0 = _transition(np.array(x - pose0[0]), np.array(y - pose0[1]))
    cov = cov + t0 @ cov0 @ t0.T  # initial-condition response, Kelly eq. 11
    return np.array([x, y, th]), cov


def eq25_mp(left: float, right: float, b: float, kl: float, kr: float, t0: float) -> np.ndarray:
    """Chong & Kleeman eq. 25 as printed, in mpmath (current precision)."""
    L, R, B, kl, kr, t0 = (mp.mpf(v) for v in (left, right, b, kl, kr, t0))
    sin, cos = mp.sin, mp.cos
    r = B * (L + R) / (2 * (L - R))
    tk = t0 + (R - L) / B
    a1 = kr**2 * abs(R) * L + kl**2 * R * abs(L)
    a2 = kr**2 * abs(R) + kl**2 * abs(L)
    a3 = kr**2 * L**2 * abs(R) + kl**2 * R**2 * abs(L)
    d2 = (L - R) ** 2
    d3 = 4 * (L - R) ** 3
    c11 = (
        -2 * r / d2 * a1 * (sin(t0) - sin(tk)) * cos(tk)
        + (r / B * cos(tk)) ** 2 * a2
        - B / d3 * (2 * (tk - t0) - sin(2 * t0) + sin(2 * tk)) * a3
    )
    c22 = (
        -2 * r / d2 * a1 * (cos(tk) - cos(t0)) * sin(tk)
        + (r / B * sin(tk)) ** 2 * a2
        - B / d3 * (2 * (tk - t0) + sin(2 * t0) - sin(2 * tk)) * a3
    )
    c33 = a2 / B**2
    c12 = (
        -r / d2 * a1 * (cos(2 * tk) - cos(t0 + tk))
        + (r / B) ** 2 * sin(2 * tk) * a2 / 2
        - B / d3 * (cos(2 * t0) - cos(2 * tk)) * a3
    )
    c13 = a1 / d2 * (sin(t0) - sin(tk)) - r / B**2 * cos(tk) * a2
    c23 = a1 / d2 * (cos(tk) - cos(t0)) - r / B**2 * sin(tk) * a2
    m = [[c11, c12, c13], [c12, c22, c23], [c13, c23, c33]]
    return np.array([[float(v) for v in row] for row in m])


def line_mp(d: float, b: float, kl: float, kr: float, t0: float) -> np.ndarray:
    """Eq. 27 (straight line, heading 0) rotated to heading ``t0``, in mpmath."""
    D, B, kl, kr, t0 = (mp.mpf(v) for v in (d, b, kl, kr, t0))
    ad = abs(D)
    ks, kd = kr**2 + kl**2, kr**2 - kl**2
    m = mp.matrix(
        [
            [ad * ks / 4, ad * D * kd / (4 * B), ad * kd / (2 * B)],
            [ad * D * kd / (4 * B), ad * D**2 * ks / (3 * B**2), ad * D * ks / (2 * B**2)],
            [ad * kd / (2 * B), ad * D * ks / (2 * B**2), ad * ks / B**2],
        ]
    )
    c, s = mp.cos(t0), mp.sin(t0)
    rot = mp.matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    out = rot * m * rot.T
    return np.array([[float(out[i, j]) for j in range(3)] for i in range(3)])


def relerr(a: np.ndarray, ref: np.ndarray) -> float:
    """Frobenius norm of the difference over the norm of the reference."""
    den = float(np.linalg.norm(ref))
    num = float(np.linalg.norm(np.asarray(a) - ref))
    return num / den if den else num

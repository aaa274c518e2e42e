"""Symmetric 3 x 3 matrices as six components, for vectorized propagation.

A symmetric matrix ``[[xx, xy, xt], [xy, yy, yt], [xt, yt, tt]]`` over the pose
``[x, y, theta]`` is held as a tuple ``(xx, xy, xt, yy, yt, tt)`` of arrays of one
shape. The two operations odokit needs in its inner loops are written out entry by entry:
the transition ``T(d) M T(d)^T`` with ``T(d) = [[1, 0, -dy], [0, 1, dx], [0, 0, 1]]``
(Kelly's Phi(t, tau) for a displacement ``d = p(t) - p(tau)``) and the rotation of the
position block by a heading. Both are exact congruences, so symmetry is kept exactly.
"""

from __future__ import annotations

import numpy as np

from odokit.core.checks import FloatArray

Sym = tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]

_FULL = np.array([0, 1, 2, 1, 3, 4, 2, 4, 5])

__all__ = ["Sym", "from_matrix", "rotate", "to_matrix", "transition", "transition_inplace"]


def transition(m: Sym, dx: FloatArray, dy: FloatArray) -> Sym:
    """``T(d) M T(d)^T`` with ``T(d) = I + n e3^T``, ``n = (-dy, dx, 0)`` (Kelly eq. 9)."""
    xx, xy, xt, yy, yt, tt = m
    nx = -dy
    ny = dx
    xt2 = xt + nx * tt
    yt2 = yt + ny * tt
    return (
        xx + nx * (xt + xt2),
        xy + nx * yt + ny * xt2,
        xt2,
        yy + ny * (yt + yt2),
        yt2,
        tt,
    )


def transition_inplace(m: FloatArray, dx: FloatArray, dy: FloatArray) -> None:
    """:func:`transition` on the rows of a (6, ...) array, in place (no temporaries of
    the matrix's size beyond two)."""
    xx, xy, xt, yy, yt, tt = m
    xt2 = xt + (-dy) * tt
    yt2 = yt + dx * tt
    xx -= dy * (xt + xt2)
    xy -= dy * yt
    xy += dx * xt2
    yy += dx * (yt + yt2)
    xt[...] = xt2
    yt[...] = yt2


def rotate(m: Sym, c: FloatArray, s: FloatArray) -> Sym:
    """``R M R^T`` with ``R`` the rotation by heading ``theta`` (``c, s = cos, sin``) on x, y."""
    xx, xy, xt, yy, yt, tt = m
    cc, ss, cs = c * c, s * s, c * s
    return (
        cc * xx - 2.0 * cs * xy + ss * yy,
        cs * (xx - yy) + (cc - ss) * xy,
        c * xt - s * yt,
        ss * xx + 2.0 * cs * xy + cc * yy,
        s * xt + c * yt,
        tt,
    )


def to_matrix(m: Sym) -> FloatArray:
    """Stack into an array of shape (..., 3, 3)."""
    shape = np.broadcast_shapes(*(np.shape(v) for v in m))
    packed = np.empty((*shape, 6))
    for i, v in enumerate(m):
        packed[..., i] = v
    out: FloatArray = packed[..., _FULL].reshape((*shape, 3, 3))
    return out


def from_matrix(p: FloatArray) -> Sym:
    """The six components of symmetric matrices of shape (..., 3, 3) (upper triangle)."""
    return (p[..., 0, 0], p[..., 0, 1], p[..., 0, 2], p[..., 1, 1], p[..., 1, 2], p[..., 2, 2])

"""``"%.17g"`` text of a float table, vectorized (the trajectory writers' hot loop).

``np.savetxt(fmt="%.17g")`` formats one number at a time in Python; here the 17
significant digits of every number come at once from numpy: ``|x| * 10**(16 - k)`` in
double-double arithmetic (Dekker's exact product; 10**p held as the pair of doubles
nearest to it), rounded to an integer, written as digits in the layout of C's ``%g``
(fixed notation for exponents -4..16, else ``d.ddde+XX``; trailing zeros dropped). The
product is accurate to about 1e-14 of a unit of the 17th digit, so a number whose
rounding is closer than 1e-9 to a tie, a NaN, an infinity or a magnitude outside
1e-280..1e280 is formatted by Python instead: the text is always exactly ``"%.17g" % x``.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

from odokit._validation import FloatArray

__all__ = ["format_g17"]

_P_MIN, _P_MAX = -300, 300
_TEN = [Fraction(10) ** p for p in range(_P_MIN, _P_MAX + 1)]
_HI = np.array([float(f) for f in _TEN])
_LO = np.array([float(f - Fraction(h)) for f, h in zip(_TEN, _HI.tolist(), strict=True)])
_SPLIT = 134217729.0  # 2**27 + 1 (Dekker)
_WIDTH = 46  # slots per number: sign, "0.", 3 zeros, 17 x (digit, point), exponent, separator


def _two_product(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``a * b == p + e`` exactly (Dekker 1971, without FMA)."""
    p = a * b
    ca, cb = _SPLIT * a, _SPLIT * b
    ah, bh = ca - (ca - a), cb - (cb - b)
    al, bl = a - ah, b - bh
    e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, e


def _scaled(a: FloatArray, k: np.ndarray) -> tuple[FloatArray, FloatArray]:
    """``a * 10**(16 - k)`` as a normalized double-double ``(hi, lo)``."""
    i = 16 - k - _P_MIN
    p, e = _two_product(a, _HI[i])
    s = e + a * _LO[i]
    hi = p + s
    return hi, s - (hi - p)


def _digits(a: FloatArray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 17 significant digits (17, n), the decimal exponents and an 'unsure' mask."""
    safe = np.where(a > 0, a, 1.0)
    k = np.floor(np.log10(safe)).astype(np.int64)
    hi, lo = _scaled(safe, k)
    for _ in range(2):  # log10 may be one off either way; compare hi + lo exactly
        low = (hi < 1e16) | ((hi == 1e16) & (lo < 0))
        high = (hi > 1e17) | ((hi == 1e17) & (lo >= 0))
        fix = np.flatnonzero(low | high)
        if fix.size == 0:
            break
        k[fix] += high[fix].astype(np.int64) - low[fix]
        hi[fix], lo[fix] = _scaled(safe[fix], k[fix])
    whole = np.floor(lo)
    frac = lo - whole
    n = hi.astype(np.int64) + whole.astype(np.int64) + (frac > 0.5)
    unsure = np.abs(frac - 0.5) < 1e-9
    carry = n >= 10**17
    n = np.where(carry, 10**16, n)
    k += carry
    unsure |= (n < 10**16) | (n >= 10**17)
    n = np.where(a > 0, n, 0)
    k = np.where(a > 0, k, 0)
    d = np.empty((17, a.shape[0]), dtype=np.uint8)
    for i in range(16, -1, -1):
        n, d[i] = np.divmod(n, 10)
    return d, k, unsure


def _text(x: FloatArray, d: np.ndarray, k: np.ndarray, seps: np.ndarray) -> bytes:
    """The ``%g`` text of the numbers ``x`` (n,) of digits ``d`` and exponents ``k``
    (:func:`_digits`), each followed by its separator byte."""
    zero = np.uint8(0)
    last = 16 - np.argmax((d != 0)[::-1], axis=0)  # index of the last nonzero digit
    last = np.where(x != 0, last, 0)
    fixed = (k >= -4) & (k < 17)
    pos = fixed & (k >= 0)
    neg = fixed & (k < 0)
    out = np.zeros((_WIDTH, x.shape[0]), dtype=np.uint8)  # one slot per row: contiguous
    out[0] = np.where(np.signbit(x), np.uint8(ord("-")), zero)
    out[1] = np.where(neg, np.uint8(ord("0")), zero)
    out[2] = np.where(neg, np.uint8(ord(".")), zero)
    for j in range(3):
        out[3 + j] = np.where(neg & (j < -k - 1), np.uint8(ord("0")), zero)
    keep = np.where(pos, np.maximum(last, k), last)
    point_at = np.where(pos, np.where(last > k, k, -1), np.where(~fixed & (last > 0), 0, -1))
    for i in range(17):
        out[6 + 2 * i] = np.where(i <= keep, d[i] + np.uint8(ord("0")), zero)
        out[7 + 2 * i] = np.where(point_at == i, np.uint8(ord(".")), zero)
    sci = ~fixed
    ek = np.abs(k)
    out[40] = np.where(sci, np.uint8(ord("e")), zero)
    out[41] = np.where(sci, np.where(k < 0, ord("-"), ord("+")), 0)
    out[42] = np.where(sci & (ek >= 100), ek // 100 + ord("0"), 0)
    out[43] = np.where(sci, ek // 10 % 10 + ord("0"), 0)
    out[44] = np.where(sci, ek % 10 + ord("0"), 0)
    out[45] = seps
    return np.ascontiguousarray(out.T).tobytes().translate(None, b"\x00")


def format_g17(table: FloatArray, sep: str) -> str:
    """Rows of ``table`` (n, m), each number ``"%.17g" % x``, joined by ``sep``, one line
    per row: exactly the text of ``np.savetxt(fh, table, fmt="%.17g", delimiter=sep)``.

    Examples
    --------
    >>> format_g17(np.array([[0.1, -0.0, 1e300], [123456.0, 1e-5, np.nan]]), ",")
    '0.10000000000000001,-0,1.0000000000000001e+300\\n123456,1.0000000000000001e-05,nan\\n'
    """
    t = np.ascontiguousarray(table, dtype=float)
    n, m = t.shape
    if n == 0:
        return ""
    x = t.ravel()
    a = np.abs(x)
    slow = ~np.isfinite(x) | ((a != 0) & ((a < 1e-280) | (a >= 1e280)))
    x = np.where(slow, 1.0, x)
    d, k, unsure = _digits(np.abs(x))
    slow_rows = (slow | (unsure & (x != 0))).reshape(n, m).any(axis=1)
    seps = np.full((n, m), ord(sep), dtype=np.uint8)
    seps[:, -1] = ord("\n")
    text = _text(x, d, k, seps.ravel()).decode("ascii")
    if not slow_rows.any():
        return text
    lines = text.split("\n")
    row = sep.join(["%.17g"] * m)
    for i in np.flatnonzero(slow_rows):
        lines[i] = row % tuple(t[i].tolist())
    return "\n".join(lines)

"""``"%.17g"`` text of a float table, vectorized (the trajectory writers' hot loop).

``np.savetxt(fmt="%.17g")`` formats one number at a time in Python; here the 17
significant digits of every number come at once from numpy: ``|x| * 10**(16 - k)`` in
double-double arithmetic (Dekker's exact product; 10**p held as the pair of doubles
nearest to it), rounded to an integer, written as digits in the layout of C's ``%g``
(fixed notation for exponents -4..16, else ``d.ddde+XX``; trailing zeros dropped). The
product is accurate to about 1e-14 of a unit of the 17th digit, so a number whose
rounding is closer than 1e-9 to a tie, a NaN, an infinity or a magnitude outside
1e-280..1e280 is formatted by Python instead: the text is always exactly ``"%.17g" % x``.

With numba installed (``odokit[fast]``), large tables (or any once numba is loaded) go
through the same algorithm compiled, one number at a time (about 5x faster than numpy:
40 ns a number against 440 ns); the text is the same, byte for byte.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable
from fractions import Fraction
from typing import IO, Any

import numpy as np

from odokit.core.checks import FloatArray

__all__ = ["expect_numbers", "format_g17", "format_g17_bytes", "uses_compiled", "write_g17"]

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
    if uses_compiled(t.size):
        return bytes(_format_compiled(t, sep)).decode("ascii")
    return _format_numpy(t, sep)


def format_g17_bytes(table: FloatArray, sep: str) -> bytes:
    """:func:`format_g17` as ASCII bytes, compiled when :func:`uses_compiled`."""
    return bytes(_ascii(np.ascontiguousarray(table, dtype=float), sep))


def write_g17(fh: IO[bytes], table: FloatArray, sep: str) -> None:
    """Write :func:`format_g17_bytes` of ``table`` into the binary file ``fh``."""
    fh.write(_ascii(np.ascontiguousarray(table, dtype=float), sep))


def _ascii(t: FloatArray, sep: str) -> bytes | memoryview:
    """The text of ``t`` as ASCII bytes, or a view of them (no copy)."""
    if uses_compiled(t.size):
        data = _format_compiled(t, sep)
        return data if isinstance(data, bytes) else data.data
    return _format_numpy(t, sep).encode("ascii")


def expect_numbers(numbers: int) -> None:
    """Announce about ``numbers`` numbers to come in tables of any size (a long trajectory
    written in chunks): from ``_FAST_MIN`` on, with numba installed, numba is imported
    now and the compiled path formats every table."""
    if numbers >= _FAST_MIN and importlib.util.find_spec("numba") is not None:
        _compiled()


def uses_compiled(numbers: int) -> bool:
    """Whether a table of ``numbers`` numbers is formatted by the compiled path: numba
    installed, and the path loaded already (:func:`expect_numbers`), or numba loaded and
    the table not tiny, or the table large enough to repay numba's import."""
    if _COMPILED or ("numba" in sys.modules and numbers >= _WARM_MIN):
        return True
    return numbers >= _FAST_MIN and importlib.util.find_spec("numba") is not None


def _format_numpy(t: FloatArray, sep: str) -> str:
    """:func:`format_g17` by numpy (module docstring)."""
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


def _format_compiled(t: FloatArray, sep: str) -> bytes | np.ndarray:
    """:func:`format_g17_bytes` by the compiled functions below (numba): a uint8 array of
    the text, or bytes when a row was formatted by Python."""
    n, m = t.shape
    if n == 0:
        return b""
    digits, text = _compiled()
    x = t.ravel()
    nk = np.empty((2, x.size), dtype=np.int64)
    unsure = digits(x, x.view(np.int64), _HI, _LO, nk)
    out = np.empty(x.size * _MAX_CHARS, dtype=np.uint8)
    data = out[: text(x, nk, m, ord(sep), _PAIRS, out)]
    if not unsure.any():
        return data
    lines = data.tobytes().split(b"\n")
    row = sep.join(["%.17g"] * m)
    for i in np.flatnonzero(unsure.reshape(n, m).any(axis=1)):
        lines[i] = (row % tuple(t[i].tolist())).encode("ascii")
    return b"\n".join(lines)


def _compiled() -> list[Callable[..., Any]]:
    """The compiled digits and text functions (numba imported and they compiled, or
    loaded from numba's cache, on the first call)."""
    if not _COMPILED:
        from numba import njit

        _COMPILED.extend(njit(cache=True)(f) for f in (_nb_digits, _nb_text))
    return _COMPILED


# ---------------------------------------------------------------- compiled (numba) path
# The same algorithm as above, one number at a time, compiled by numba when it is
# installed (``odokit[fast]``): the functions below are plain Python until
# :func:`_compiled` compiles them (cached on disk), so numba is imported only on demand.
_MAX_CHARS = 25  # "%.17g" is at most 24 characters ("-1.2345678901234567e-100"), + separator
# numbers from which the compiled path repays numba's import and cache load (~0.35 s):
# numpy formats 1e6 numbers in about 0.45 s, the compiled path in 0.08 s
_FAST_MIN = 1 << 21
_WARM_MIN = 1 << 14  # numba loaded: its first compiled call still costs about 0.25 s
_COMPILED: list[Callable[..., Any]] = []
_PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), dtype=np.uint8)
_U1, _U2, _U100 = np.uint64(1), np.uint64(2), np.uint64(100)


def _nb_digits(x, bits, hi_t, lo_t, nk):  # type: ignore[no-untyped-def]
    """17-digit integers ``nk[0]`` and decimal exponents ``nk[1]`` of ``x`` (``bits``: its
    bits as int64); whether each number needs Python's formatting (not finite, out of
    range, close to a tie)."""
    unsure = np.zeros(x.shape[0], dtype=np.bool_)
    for j in range(x.shape[0]):
        a = abs(x[j])
        nk[0, j] = 0
        nk[1, j] = 0
        if a == 0.0:
            continue
        if not (a >= 1e-280 and a < 1e280):  # NaN, infinities, extremes
            unsure[j] = True
            continue
        # floor(log10(a)), from the binary exponent: k or k - 1, told by 10**(k + 1)
        k = ((((bits[j] >> 52) & 0x7FF) - 1023) * 78913) >> 18
        if a >= hi_t[k + 1 - _P_MIN]:
            k += 1
        hi = lo = 0.0
        found = False
        for _ in range(3):  # log10 may be one off either way; compare hi + lo exactly
            i = 16 - k - _P_MIN
            b, blo = hi_t[i], lo_t[i]
            p = a * b
            ca, cb = _SPLIT * a, _SPLIT * b
            ah, bh = ca - (ca - a), cb - (cb - b)
            al, bl = a - ah, b - bh
            e = ((ah * bh - p) + ah * bl + al * bh) + al * bl
            s = e + a * blo
            hi = p + s
            lo = s - (hi - p)
            if hi < 1e16 or (hi == 1e16 and lo < 0):
                k -= 1
            elif hi > 1e17 or (hi == 1e17 and lo >= 0):
                k += 1
            else:
                found = True
                break
        if not found:
            unsure[j] = True
            continue
        whole = np.floor(lo)
        frac = lo - whole
        n = int(hi) + int(whole) + (1 if frac > 0.5 else 0)
        if abs(frac - 0.5) < 1e-9:
            unsure[j] = True
        if n >= 10**17:
            n = 10**16
            k += 1
        if n < 10**16 or n >= 10**17:
            unsure[j] = True
        nk[0, j] = n
        nk[1, j] = k
    return unsure


def _nb_text(x, nk, m, sep, pairs, out):  # type: ignore[no-untyped-def]
    """Write the ``%g`` text of ``x`` (rows of ``m`` numbers, each followed by ``sep`` or,
    the last of a row, a newline) into ``out``; returns the number of bytes."""
    d = np.empty(17, dtype=np.uint8)  # the digits' characters
    w = 0
    for j in range(x.shape[0]):
        n, k = np.uint64(nk[0, j]), nk[1, j]
        for i in range(8):  # two digits at a time, unsigned: no sign corrections
            q = n // _U100
            r = _U2 * (n - q * _U100)
            d[15 - 2 * i], d[16 - 2 * i] = pairs[r], pairs[r + _U1]
            n = q
        d[0] = pairs[_U2 * n + _U1]
        last = 16
        while last > 0 and d[last] == 48:
            last -= 1
        if np.copysign(1.0, x[j]) < 0:
            out[w] = 45  # -
            w += 1
        if -4 <= k < 0:  # 0.000ddd
            out[w], out[w + 1] = 48, 46
            w += 2
            for _ in range(-k - 1):
                out[w] = 48
                w += 1
        if 0 <= k < 17:
            keep, point = max(last, k), (k if last > k else -1)
        else:
            keep, point = last, (0 if last > 0 and (k >= 17 or k < -4) else -1)
        for i in range(keep + 1):
            out[w] = d[i]
            w += 1
            if i == point:
                out[w] = 46
                w += 1
        if k >= 17 or k < -4:
            ek = abs(k)
            out[w], out[w + 1] = 101, 45 if k < 0 else 43
            w += 2
            if ek >= 100:
                out[w] = 48 + ek // 100
                w += 1
            out[w], out[w + 1] = 48 + ek // 10 % 10, 48 + ek % 10
            w += 2
        out[w] = 10 if j % m == m - 1 else sep
        w += 1
    return w

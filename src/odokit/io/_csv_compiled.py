"""Compiled (numba) parsing of the plainest CSV numbers, for :mod:`odokit.io._csv`."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import numpy as np

from odokit.core.checks import FloatArray

__all__ = ["parse_compiled"]

# ------------------------------------------------------- compiled (numba) number parsing
# With numba loaded already (``odokit[fast]``, e.g. by ``odokit dead-reckon`` on a long
# log), the cells of a chunk in the plainest form, ``[+-]digits[.digits][e[+-]digits]``
# with at most 2**53 as the digits' integer and a power of ten within 1e-22..1e22, are
# parsed by one compiled pass: that integer times or divided by the power of ten, both
# exact, is one correctly rounded operation (Clinger 1990), the very double ``float`` and
# ``np.loadtxt`` give. A chunk with any other cell is parsed by ``np.loadtxt`` as before.
_COMPILED: list[Callable[..., Any]] = []
_POW10 = np.array([10.0**i for i in range(23)])


def parse_compiled(text: str, rows: int, fields: int, idx: list[int]) -> FloatArray | None:
    """The columns ``idx`` of ``rows`` rows of ``fields`` fields (``text``, rows joined by
    newlines), or None when numba is not loaded or a cell is not in the plain form (the
    caller parses it then)."""
    if not _COMPILED:
        if "numba" not in sys.modules or len(text) < 1 << 17:  # numba loaded, long
            return None
        from numba import njit

        _COMPILED.append(njit(cache=True)(_nb_parse))
    where = np.full(fields, -1, dtype=np.int64)
    where[idx] = np.arange(len(idx))
    out = np.empty((rows, len(idx)))
    buf = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    ok: bool = _COMPILED[0](buf, where, _POW10, out)
    return out if ok else None


def _nb_parse(buf, where, pow10, out):  # type: ignore[no-untyped-def]
    """Parse ``buf`` (rows joined by newlines, fields by commas) into ``out``: field ``f``
    into column ``where[f]`` (skipped if negative); False at a cell outside the plain form."""
    row, col, pos, n = 0, 0, 0, buf.size
    while pos <= n:
        if row >= out.shape[0] or col >= where.size:
            return False
        j = where[col]
        if j < 0:
            while pos < n and buf[pos] != 44 and buf[pos] != 10:
                pos += 1
        else:
            neg = pos < n and buf[pos] == 45
            if pos < n and (buf[pos] == 45 or buf[pos] == 43):
                pos += 1
            m, e, digits = 0, 0, 0
            dot = False
            while pos < n:
                c = buf[pos]
                if 48 <= c <= 57:
                    m = m * 10 + (c - 48)
                    digits += 1
                    e -= 1 if dot else 0
                    if m > 9007199254740992:  # 2**53
                        return False
                elif c == 46 and not dot:
                    dot = True
                else:
                    break
                pos += 1
            if digits == 0:
                return False
            if pos < n and (buf[pos] == 101 or buf[pos] == 69):  # e, E
                pos += 1
                sign = -1 if pos < n and buf[pos] == 45 else 1
                if pos < n and (buf[pos] == 45 or buf[pos] == 43):
                    pos += 1
                x, xd = 0, 0
                while pos < n and 48 <= buf[pos] <= 57 and xd < 6:
                    x, xd = x * 10 + (buf[pos] - 48), xd + 1
                    pos += 1
                if xd == 0:
                    return False
                e += sign * x
            if m != 0 and (e > 22 or e < -22):
                return False
            v = 0.0 if m == 0 else float(m) * pow10[e] if e >= 0 else float(m) / pow10[-e]
            out[row, j] = -v if neg else v
        if pos < n and buf[pos] == 44:
            col += 1
        elif pos >= n or buf[pos] == 10:
            if col != where.size - 1:
                return False
            row, col = row + 1, 0
        else:
            return False
        pos += 1
    return row == out.shape[0]

"""Hardware encoder counters: increments from raw readings that wrap around.

A ``bits``-bit counter holds readings modulo ``m = 2**bits``; readings are accepted
signed or unsigned alike, in ``[-2**(bits-1), 2**bits)``. The increment between two
readings is their difference mapped into ``[-m/2, m/2)``; a difference of exactly
``-m/2`` (half the range) is ambiguous with a wrap-around and rejected. It is the rule
of :class:`odokit.core.online.OdometryEstimator` (one reading at a time,
:func:`wrap_increment`; the tests hold the two equal), applied by the log reader to a
whole column at once (:func:`counter_increments`).

Without a counter width, a jump of more than half a 16-bit range (the smallest counter
in use, :data:`WRAP_SUSPECT_TICKS`) between two cumulative counts is what a wrap-around
looks like; :func:`first_suspect_jump` finds it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from odokit.errors import CounterError, OdokitInputError

__all__ = [
    "WRAP_SUSPECT_TICKS",
    "check_counter_bits",
    "counter_increments",
    "first_suspect_jump",
    "wrap_increment",
]

IntArray = NDArray[np.int64]

# half the range of a 16-bit counter: a larger jump between two readings of unknown width
WRAP_SUSPECT_TICKS = 2**15


def check_counter_bits(bits: object, name: str = "counter_bits") -> int:
    """``bits`` if it is a whole number in 2..64, else :class:`OdokitInputError`."""
    if isinstance(bits, bool) or not isinstance(bits, int | np.integer) or not 2 <= bits <= 64:
        raise OdokitInputError(f"Expected `{name}` in 2..64, got {bits!r}")
    return int(bits)


def wrap_increment(new: int, old: int, bits: int | None, name: str = "count") -> int:
    """The increment from reading ``old`` to ``new`` of a ``bits``-bit counter (module
    docstring); ``bits`` None: unbounded counts, ``new - old``.

    >>> wrap_increment(4, 65530, 16)
    10
    >>> wrap_increment(-3, 2, 16)
    -5
    """
    if bits is None:
        return new - old
    lo, hi, m = -(2 ** (bits - 1)), 2**bits, 2**bits
    if not lo <= new < hi:
        raise OdokitInputError(
            f"`{name}` = {new} is outside a {bits}-bit counter's range [{lo}, {hi})"
        )
    d = (new - old) % m
    if d >= m // 2:
        d -= m
    if d == -(m // 2):
        raise OdokitInputError(
            f"`{name}` jumped by half the {bits}-bit range in one update: "
            "ambiguous with a wrap-around; update more often"
        )
    return int(d)


def counter_increments(
    counts: ArrayLike, bits: int, previous: int | None = None, name: str = "counts"
) -> IntArray:
    """Increments of successive readings ``counts`` (N,) of a ``bits``-bit counter.

    Element ``i`` is the increment from reading ``i - 1`` to ``i`` (:func:`wrap_increment`
    applied along the array); element 0 is from ``previous``, or 0 when ``previous`` is
    None. Readings must be whole numbers in the counter's range; a reading that is not,
    or an ambiguous jump, raises :class:`CounterError` with its index.

    >>> counter_increments([65530, 4, 2], 16).tolist()
    [0, 10, -2]
    """
    bits = check_counter_bits(bits)
    c = np.asarray(counts, dtype=np.float64).reshape(-1)
    lo, hi = -(2.0 ** (bits - 1)), 2.0**bits
    bad = np.flatnonzero(~((c >= lo) & (c < hi) & (c == np.round(c)) & (np.abs(c) <= 2.0**53)))
    if bad.size:
        i = int(bad[0])
        what = (
            "beyond 2**53, where float64 readings lose ticks"
            if abs(c[i]) > 2.0**53 and np.isfinite(c[i])
            else f"not a whole number in a {bits}-bit counter's range [{int(lo)}, {int(hi)})"
        )
        raise CounterError(f"`{name}` = {float(c[i])!r} is {what}", i)
    ints = c.astype(np.int64)
    first = ints[:1] if previous is None else np.array([previous], dtype=np.int64)
    diff = np.diff(ints, prepend=first)  # |diff| < 2**54: exact in int64
    half = np.int64(2 ** min(bits - 1, 62))
    if bits <= 62:
        inc = (diff + half) % np.int64(2**bits) - half  # into [-m/2, m/2)
    else:
        inc = diff  # readings within 2**53 never differ by half the range (>= 2**62)
    amb = np.flatnonzero(inc == -half)
    if amb.size:
        i = int(amb[0])
        raise CounterError(
            f"`{name}` jumped by half the {bits}-bit range at one reading: ambiguous with "
            "a wrap-around",
            i,
        )
    out: IntArray = inc.astype(np.int64)
    return out


def first_suspect_jump(increments: ArrayLike) -> int | None:
    """The index of the first increment larger in magnitude than
    :data:`WRAP_SUSPECT_TICKS` (a wrap-around of a counter of unknown width), or None."""
    big = np.flatnonzero(np.abs(np.asarray(increments, dtype=np.float64)) > WRAP_SUSPECT_TICKS)
    return int(big[0]) if big.size else None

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

from typing import Any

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
    or an ambiguous jump, raises :class:`CounterError` with its index. Integer readings
    (an int64 array, or Python ints up to ``2**64``) are differenced exactly; float
    readings beyond ``2**53`` are refused (float64 loses ticks there).

    >>> counter_increments([65530, 4, 2], 16).tolist()
    [0, 10, -2]
    """
    bits = check_counter_bits(bits)
    c = _exact_counts(counts, bits, name)
    m = 2**bits
    first = c[:1] if previous is None else np.array([int(previous)], dtype=c.dtype)
    big = c.dtype == object
    if not big and first.size and abs(int(first[0])) >= 2**62:
        c, first, big = c.astype(object), first.astype(object), True
    diff = np.diff(c, prepend=first)  # int64 readings within 2**62: exact
    if big or bits <= 62:
        inc = (diff + m // 2) % m - m // 2  # into [-m/2, m/2)
    else:
        inc = diff  # readings within 2**62 never differ by half the range (>= 2**62)
    amb = np.flatnonzero(inc == -(m // 2))
    if amb.size:
        i = int(amb[0])
        raise CounterError(
            f"`{name}` jumped by half the {bits}-bit range at one reading: ambiguous with "
            "a wrap-around",
            i,
        )
    out: IntArray = inc.astype(np.int64)
    return out


def _exact_counts(counts: ArrayLike, bits: int, name: str) -> NDArray[Any]:
    """``counts`` as int64 (object ints beyond ``2**62``), each checked a whole number in
    the ``bits``-bit counter's range; float readings beyond ``2**53`` refused."""
    seq = isinstance(counts, list | tuple) and all(map(_is_int, counts))
    a = (np.array(counts, dtype=object) if seq else np.asarray(counts)).reshape(-1)
    lo, hi = -(2 ** (bits - 1)), 2**bits
    if a.dtype.kind in "iu" or (a.dtype == object and all(_is_int(v) for v in a)):
        ints = a.astype(object) if a.dtype.kind == "u" else a
        bad = [i for i, v in enumerate(ints) if not lo <= int(v) < hi]
        if bad:
            i = bad[0]
            raise CounterError(
                f"`{name}` = {int(ints[i])} is not a whole number in a {bits}-bit counter's "
                f"range [{lo}, {hi})",
                i,
            )
        if ints.size and max(abs(int(ints.min())), abs(int(ints.max()))) < 2**62:
            return ints.astype(np.int64)
        return np.array([int(v) for v in ints], dtype=object)
    c = np.asarray(a, dtype=np.float64)
    ok = (c >= lo) & (c < hi) & (c == np.round(c)) & (np.abs(c) < 2.0**53)
    bad_f = np.flatnonzero(~ok)
    if bad_f.size:
        i = int(bad_f[0])
        what = (
            "beyond 2**53, where float64 readings lose ticks (give the counts as integers)"
            if abs(c[i]) >= 2.0**53 and np.isfinite(c[i])
            else f"not a whole number in a {bits}-bit counter's range [{lo}, {hi})"
        )
        raise CounterError(f"`{name}` = {float(c[i])!r} is {what}", i)
    return c.astype(np.int64)


def _is_int(v: object) -> bool:
    return isinstance(v, int | np.integer) and not isinstance(v, bool)


def first_suspect_jump(increments: ArrayLike) -> int | None:
    """The index of the first increment larger in magnitude than
    :data:`WRAP_SUSPECT_TICKS` (a wrap-around of a counter of unknown width), or None."""
    big = np.flatnonzero(np.abs(np.asarray(increments, dtype=np.float64)) > WRAP_SUSPECT_TICKS)
    return int(big[0]) if big.size else None

"""Is a wheel log physical? Bounds on what a wheeled robot can do, checked at the boundary.

A log read the wrong way gives numbers that look like odometry and are not: cumulative
counts read as increments (a 1.7 m square ends 253 m away, turned by -3406 rad), a wrong
encoder resolution, wheel diameters in mm (``84`` for 0.084 m), times in ms or ns.
:func:`check_motion` refuses what no wheeled robot does, with the bounds of
:class:`MotionLimits` (a robot file's ``[limits]`` table, else generous defaults); for each
sample ``i``, the cycle from ``t[i - 1]`` to ``t[i]`` with wheel distances
``d_left[i], d_right[i]`` (m) and wheel base ``b``:

* the sample interval: the median of the log's first :data:`INTERVALS` intervals
  ``dt_i = t[i] - t[i - 1]`` is at most ``sample_interval`` (default 5 s: a wheel log is
  sampled at 1 Hz or faster, and a log stamped in ms, us or ns read as seconds is not;
  a shorter log is not checked for it, and a pause later in a log is no alarm);
* each wheel's speed ``|d_i / dt_i|`` is at most ``wheel_speed`` (default 20 m/s);
* the turn rate ``|d_right_i - d_left_i| / (b dt_i)`` is at most ``turn_rate`` (default
  50 rad/s, eight turns a second);
* each wheel's acceleration: ``|v_i - v_(i-1)|`` is at most ``wheel_acceleration dt_i``
  (default 200 m/s^2, 20 g) plus what the wheel distances' resolution ``q`` allows (one
  step of ``q`` in each of the two speeds, ``q / dt_i + q / dt_(i-1)``; ``q`` the smallest
  nonzero ``|d|`` of the samples checked, one tick of a tick log), so that the jitter of
  a fast-sampled encoder is no alarm.

The first sample of a log has no interval (no time before it) and is not checked; a log
read in chunks passes the :class:`MotionState` that each call returns to the next, so
that the chunks are checked as one log. :func:`check_geometry` bounds a robot's geometry
the same way (a wheel at most 5 m across, a wheel base at most 20 m), :func:`check_truth`
a ground truth; :mod:`odokit.core.wheel_truth` the wheels against the ground truth of the
same run (a wrong encoder resolution, headings in degrees, wheels swapped).

The bundled real robot moves at 0.17 m/s at most, turns at 1.3 rad/s and accelerates at
1.5 m/s^2 (``tests/test_log_options.py`` checks that no bundled run, example log or test
input trips a bound).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from odokit.core.checks import FloatArray, as_finite, as_positive_scalar
from odokit.core.robot import DiffDrive
from odokit.core.stats import wrap_angle
from odokit.errors import ImplausibleInputError, OdokitInputError

__all__ = [
    "DEFAULT_LIMITS",
    "INTERVALS",
    "MAX_WHEEL_BASE",
    "MAX_WHEEL_DIAMETER",
    "MotionLimits",
    "MotionState",
    "check_geometry",
    "check_motion",
    "check_truth",
]

MAX_WHEEL_DIAMETER = 5.0  # m: a mining truck's tyre is 4 m across
TRUTH_AT_START = 0.01  # m and rad: a ground truth relative to the start begins within this
# (zeroed on an averaged start pose it may be off by a few mm; a world frame is off by metres)
MAX_WHEEL_BASE = 20.0  # m
INTERVALS = 10  # the sample interval is that of the log's first this many (module docstring)


@dataclass(frozen=True)
class MotionLimits:
    """Bounds on a wheeled robot's motion (module docstring); each > 0.

    ``wheel_speed`` m/s, ``turn_rate`` rad/s, ``wheel_acceleration`` m/s^2 and
    ``sample_interval`` s (the median interval between samples). A robot file's
    ``[limits]`` table sets them for its robot.
    """

    wheel_speed: float = 20.0
    turn_rate: float = 50.0
    wheel_acceleration: float = 200.0
    sample_interval: float = 5.0

    def __post_init__(self) -> None:
        for name in ("wheel_speed", "turn_rate", "wheel_acceleration", "sample_interval"):
            as_positive_scalar(getattr(self, name), f"MotionLimits.{name}")


DEFAULT_LIMITS = MotionLimits()  # the generous defaults for wheeled robots


@dataclass(frozen=True)
class MotionState:
    """What the check of the next chunk needs of the samples before it: the last time
    ``t`` (s), the last interval ``dt`` (s) and wheel speeds ``speeds`` (m/s, left and
    right), None where the log has not had them yet; the log's first intervals (s), until
    :data:`INTERVALS` of them are checked."""

    t: float | None = None
    dt: float | None = None
    speeds: tuple[float, float] | None = None
    intervals: tuple[float, ...] = ()


# the likely mistakes of each bound, for a caller that cannot tell them apart
_CAUSES = {
    "sample_interval": "times in ms, us or ns read as seconds?",
    "wheel_speed": "cumulative counts read as increments, a wrong encoder resolution "
    "(ticks per revolution) or wheel diameters not in m?",
    "turn_rate": "cumulative counts read as increments, a wrong encoder resolution or a "
    "wheel base not in m?",
    "wheel_acceleration": "cumulative counts read as increments, a counter glitch or times "
    "that are not the samples'?",
}


def _refuse(quantity: str, index: int, detail: str, value: float) -> ImplausibleInputError:
    return ImplausibleInputError(
        f"sample {index}: {detail}: {_CAUSES[quantity]}", index, quantity, detail, value
    )


def check_motion(
    t: ArrayLike,
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float,
    limits: MotionLimits = MotionLimits(),
    state: MotionState = MotionState(),
) -> MotionState:
    """Refuse motion no wheeled robot makes (module docstring); return the state after it.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, s, increasing.
    d_left, d_right : array_like, shape (N,)
        Each wheel's distance over the cycle ending at ``t[i]``, m.
    wheel_base : float
        m (> 0).
    limits : MotionLimits
        The bounds.
    state : MotionState
        What the samples before these ended with (the default: these are the first).

    Raises
    ------
    ImplausibleInputError
        The first sample out of bounds: its ``index`` in ``t``, the ``quantity``, and a
        message with the value, the bound and the likely mistakes.

    Examples
    --------
    >>> s = check_motion([0.0, 0.1, 0.2], [0.0, 0.01, 0.01], [0.0, 0.01, 0.012], 0.2)
    >>> s.t
    0.2
    >>> check_motion([0.0, 0.1], [0.0, 3.0], [0.0, 3.0], 0.2)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    odokit.errors.ImplausibleInputError: sample 1: the left wheel's speed is 30 m/s, ...
    """
    tt = as_finite(t, "t")
    dl, dr = as_finite(d_left, "d_left"), as_finite(d_right, "d_right")
    if tt.ndim != 1 or dl.shape != tt.shape or dr.shape != tt.shape:
        raise OdokitInputError(
            f"Expected `t`, `d_left`, `d_right` of one shape (N,), got {tt.shape}, "
            f"{dl.shape}, {dr.shape}"
        )
    b = as_positive_scalar(wheel_base, "wheel_base")
    if tt.size == 0:
        return state
    first = 0 if state.t is not None else 1  # the first sample of a log has no interval
    if tt.size <= first:
        return MotionState(float(tt[-1]))
    dt = np.diff(tt, prepend=tt[0] if state.t is None else state.t)[first:]
    if np.any(dt <= 0):
        k = first + int(np.argmax(dt <= 0))
        raise OdokitInputError(f"Expected `t` to increase strictly, got {tt[k]!r} at {k}")
    d = np.stack((dl[first:], dr[first:]))  # (2, m): samples first, first + 1, ...
    v = d / dt
    found, intervals = _interval(dt, limits, state.intervals)
    found += _speeds(v, d, dt, b, limits) + _accelerations(v, d, dt, limits, state)
    if found:
        k, quantity, detail, value = min(found, key=lambda f: f[0])
        raise _refuse(quantity, first + k, detail, value)
    speeds = (float(v[0, -1]), float(v[1, -1]))
    return MotionState(float(tt[-1]), float(dt[-1]), speeds, intervals)


Finding = tuple[int, str, str, float]  # (sample, quantity, what was found, its value)


def _interval(
    dt: FloatArray, limits: MotionLimits, seen: tuple[float, ...]
) -> tuple[list[Finding], tuple[float, ...]]:
    """The check of the log's first intervals, once :data:`INTERVALS` are in: findings
    (index in ``dt``) and the intervals kept for the next call."""
    if len(seen) >= INTERVALS:
        return [], seen
    more = INTERVALS - len(seen)
    first = (*seen, *(float(x) for x in dt[:more]))
    if len(first) < INTERVALS:
        return [], first
    median = float(np.median(first))
    if median <= limits.sample_interval:
        return [], first
    detail = (
        f"its first {INTERVALS} samples are {median:.4g} s apart (median), more than "
        f"{limits.sample_interval:g} s"
    )
    return [(more - 1, "sample_interval", detail, median)], first


def _speeds(
    v: FloatArray, d: FloatArray, dt: FloatArray, b: float, limits: MotionLimits
) -> list[Finding]:
    found = []
    for j, name in enumerate(("left", "right")):
        fast = np.abs(v[j]) > limits.wheel_speed
        if fast.any():
            k = int(np.argmax(fast))
            detail = (
                f"the {name} wheel's speed is {abs(v[j, k]):.4g} m/s, beyond "
                f"{limits.wheel_speed:g} m/s"
            )
            found.append((k, "wheel_speed", detail, float(v[j, k])))
    turn = np.abs(d[1] - d[0]) / (b * dt)
    spin = turn > limits.turn_rate
    if spin.any():
        k = int(np.argmax(spin))
        detail = f"the robot turns at {turn[k]:.4g} rad/s, beyond {limits.turn_rate:g} rad/s"
        found.append((k, "turn_rate", detail, float(turn[k])))
    return found


def _accelerations(
    v: FloatArray, d: FloatArray, dt: FloatArray, limits: MotionLimits, state: MotionState
) -> list[Finding]:
    """The speed change from the sample before, beyond the bound and what the resolution
    of the distances allows (module docstring)."""
    v0, dt0 = np.full((2, 1), np.nan), np.nan  # the log's second sample: no speed before
    if state.speeds is not None and state.dt is not None:
        v0, dt0 = np.array(state.speeds)[:, None], state.dt
    prev_v = np.concatenate((v0, v[:, :-1]), axis=1)
    prev_dt = np.concatenate(([dt0], dt[:-1]))
    nonzero = np.abs(d[d != 0])
    q = float(nonzero.min()) if nonzero.size else 0.0  # the resolution: one tick, say
    allowed = limits.wheel_acceleration * dt + q / dt + q / prev_dt
    with np.errstate(invalid="ignore"):
        jump = np.abs(v - prev_v) > allowed  # False where there is no speed before
    found = []
    for j, name in enumerate(("left", "right")):
        if jump[j].any():
            k = int(np.argmax(jump[j]))
            a = abs(v[j, k] - prev_v[j, k]) / dt[k]
            detail = (
                f"the {name} wheel's speed changes at {a:.4g} m/s^2, beyond "
                f"{limits.wheel_acceleration:g} m/s^2"
            )
            found.append((k, "wheel_acceleration", detail, a))
    return found


def check_geometry(robot: DiffDrive) -> DiffDrive:
    """``robot`` if its wheels are at most :data:`MAX_WHEEL_DIAMETER` across and its wheel
    base at most :data:`MAX_WHEEL_BASE`, else :class:`ImplausibleInputError` naming the
    value and the likely mistake (mm written for m)."""
    for name, bound in (
        ("left_diameter", MAX_WHEEL_DIAMETER),
        ("right_diameter", MAX_WHEEL_DIAMETER),
        ("wheel_base", MAX_WHEEL_BASE),
    ):
        value = float(getattr(robot, name))
        if value > bound:
            detail = f"`{name}` = {value:g} m, more than {bound:g} m"
            raise ImplausibleInputError(
                f"{detail}: written in mm? give metres ({value / 1000:g})",
                None,
                name,
                detail,
                value,
            )
    return robot


def check_truth(t: ArrayLike, gt: ArrayLike, limits: MotionLimits = MotionLimits()) -> None:
    """Refuse a ground truth ``gt`` (N, 3: x, y m, heading rad, relative to the start pose)
    that no wheeled robot gives at times ``t`` (N,): one not starting at the origin (to
    :data:`TRUTH_AT_START`: given in the world frame?), samples further apart than
    ``sample_interval`` (median of the first :data:`INTERVALS`: times in ms?), a speed beyond
    ``wheel_speed`` (positions in mm?) or a turn rate beyond ``turn_rate`` (headings in
    degrees?; the heading's steps wrapped to (-pi, pi], so a heading kept in (-pi, pi] is no
    alarm). Raises :class:`~odokit.errors.ImplausibleInputError` naming the sample.

    >>> check_truth([0.0, 0.05, 0.1], [[0, 0, 0], [0.01, 0, 0.05], [0.02, 0, 0.1]])
    >>> check_truth([0.0, 0.05], [[0, 0, 0], [10.0, 0, 0]])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    odokit.errors.ImplausibleInputError: sample 1: the ground truth moves at 200 m/s, ...
    """
    tt, g = as_finite(t, "t"), as_finite(gt, "gt")
    if tt.ndim != 1 or g.shape != (tt.size, 3) or tt.size < 2:
        raise OdokitInputError(
            f"Expected `t` (N,) and `gt` (N, 3), N >= 2, got {tt.shape}, {g.shape}"
        )
    start = np.abs(g[0])
    if np.any(start > TRUTH_AT_START):
        raise ImplausibleInputError(
            f"sample 0: the ground truth starts at x, y, heading = {g[0, 0]:.4g} m, "
            f"{g[0, 1]:.4g} m, {g[0, 2]:.4g} rad, not at the origin: give it relative to "
            "the run's start pose (or read with the columns in the documented order)",
            0, "truth_start", "not at the origin", float(start.max()),
        )  # fmt: skip
    dt = np.diff(tt)
    found = [  # the log's interval check, its index moved from dt to the samples
        (k + 1, q, f"{detail}: times in ms, us or ns? (give them in seconds)", v)
        for k, q, detail, v in _interval(dt, limits, ())[0]
    ]
    speed = np.hypot(*np.diff(g[:, :2], axis=0).T) / dt
    turn = np.abs(wrap_angle(np.diff(g[:, 2]))) / dt
    for quantity, value, unit, why in (
        ("wheel_speed", speed, "m/s", "positions in mm?"),
        ("turn_rate", turn, "rad/s", "headings in degrees?"),
    ):
        bound = getattr(limits, quantity)
        if np.any(value > bound):
            k = int(np.argmax(value > bound))
            what = "moves" if quantity == "wheel_speed" else "turns"
            detail = f"the ground truth {what} at {value[k]:.4g} {unit}, beyond {bound:g} {unit}"
            found.append((k + 1, quantity, f"{detail}: {why}", float(value[k])))
    if found:
        k, quantity, detail, value = min(found, key=lambda f: f[0])
        raise ImplausibleInputError(f"sample {k}: {detail}", k, quantity, detail, value)

"""Do a run's wheels and its ground truth describe the same motion? Mistakes no reader sees.

A run with ground truth (``t``, ``gt`` (N + 1,), (N + 1, 3); the wheel distances ``d_left``,
``d_right`` (N,) m under the robot's geometry) can pass every bound of
:mod:`odokit.core.plausibility` and still be no run of this robot: an encoder resolution off
by 2 or 4 (x2 or x4 decoding), headings in degrees turning slowly (below the ground-truth
check's 50 rad/s), left and right swapped, positions in cm. No calibration mends a factor of
2, and each gives believable numbers. :func:`wheel_truth_ratios` compares the two over
windows of :data:`WINDOW` s (window ``j`` holds the samples with
``floor((t - t[0]) / WINDOW) = j``: O(N) whatever the time unit), as least-squares ratios
``r = sum(g w) / sum(w^2)`` of the ground truth's ``g`` against the wheels' ``w``:

* **distance**: ``g`` the marker's displacement ``|p_end - p_start|``, ``w`` the wheels'
  ``|d_L + d_R| / 2``, over the windows that travel at least :data:`MIN_STEP` m (the length
  of a ground truth's noisy displacement is biased up where it hardly moves) and turn at most
  :data:`MAX_STEP_TURN` rad (a marker off the axle moves on a turn: its lever arm times the
  angle); counted when those windows travel :data:`MIN_DISTANCE` m in all;
* **turn**: ``g`` the heading change (unwrapped sample by sample), ``w`` the wheels'
  ``(d_R - d_L) / b``, over the windows that turn at least :data:`MIN_TURN_STEP` rad;
  counted when they turn :data:`MIN_TURN` rad in all; and the same with the heading
  unwrapped as degrees (period 360), which names degrees where the radian unwrap mangled
  steps of more than pi;
* **turn the other way round**: the wheels' turn against the ground truth's,
  ``sum(g w) / sum(g^2)``, over the windows where the *ground truth* turns at least
  :data:`MIN_TURN_STEP` rad and :data:`NOISE_STEPS` times the noise of a window's heading
  change (``sqrt 2`` times the heading's own, ``MAD(second differences) / 0.6745 / sqrt 6``
  for white noise on a heading that moves smoothly), :data:`MIN_TURN` in all: a ground truth
  that turns where the wheels do not (a straight run's heading in degrees: its wander times
  57) gives near 0, where the forward ratio, on wheels that hardly turn, has nothing to
  compare; a noisy heading's windows are not taken for turns.

* **the arcs' distance**: as the distance, over the windows that travel :data:`MIN_STEP`
  and turn more than :data:`MAX_STEP_TURN` (the ground truth's chord lengthened to its arc,
  ``x / sin x`` of half its turn); where the run has too little straight motion (circles,
  a new user's x0.5 resolution on them was no alarm), a ratio outside
  :data:`DISTANCE_BAND` that the turn ratio repeats to :data:`UNIFORM` is one scale of the
  wheels' (a skid-steer turns less but drives the same distance; a marker off the axle on
  a tight circle lengthens the distance, not the turn). On spot turns alone a wrong
  resolution and a skid-steer's slip look alike, and neither is refused.

:func:`check_wheels_against_truth` refuses a ratio outside :data:`DISTANCE_BAND` or
:data:`TURN_BAND` (wide below: a skid-steer calibrated as a differential drive turns 1.5-5
times less than its track says), or a degrees ratio inside :data:`DEGREES` (a radian
heading's is its radian ratio, or negative where it is kept in (-pi, pi]: its wrap steps
oppose the turn), naming the likely mistake from the ratio's size and sign.
Every bundled run of both days: distance 0.98-1.00, turn 0.97-1.03
(``tests/cli/test_truth_check.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike

from odokit.core.checks import FloatArray, as_finite, as_positive_scalar
from odokit.errors import ImplausibleInputError, OdokitInputError

__all__ = [
    "DISTANCE_BAND",
    "TURN_BAND",
    "WINDOW",
    "WheelTruthRatios",
    "check_wheels_against_truth",
    "wheel_truth_ratios",
]

WINDOW = 2.0  # s; longer than a clock offset between GT and encoders (bundled: up to 0.23 s)
MIN_STEP = 0.05  # m a window travels to count for the distance
MAX_STEP_TURN = 0.2  # rad a window turns at most to count for the distance
MIN_DISTANCE = 0.5  # m the counted windows travel in all
MIN_TURN_STEP = 0.1  # rad a window turns to count for the turn
MIN_TURN = 1.0  # rad the counted windows turn in all
DISTANCE_BAND = (2 / 3, 1.5)
TURN_BAND = (0.1, 1.5)
DEGREES = (10.0, 100.0)  # a turn ratio, heading unwrapped as degrees: 180/pi over the slip
NOISE_STEPS = 6.0  # a window's ground-truth turn counts as one beyond this many noise sds
UNIFORM = 0.25  # arcs' distance and turn ratios this close: one scale (the wheels')


@dataclass(frozen=True)
class WheelTruthRatios:
    """The ground truth against the wheels (module docstring): ``distance``, ``turn``,
    ``turn_degrees`` (the heading read as degrees), ``turn_reverse`` (the wheels' turn
    against the ground truth's) and ``arc_distance`` (the distance on the windows that turn),
    each None where the run moves too little for it."""

    distance: float | None
    turn: float | None
    turn_degrees: float | None
    turn_reverse: float | None = None
    arc_distance: float | None = None


def _ratio(g: FloatArray, w: FloatArray, use: npt.NDArray[np.bool_], least: float) -> float | None:
    if not np.sum(np.abs(w[use])) >= least:
        return None
    return float(np.sum(g[use] * w[use]) / np.sum(w[use] ** 2))


def wheel_truth_ratios(
    t: ArrayLike, gt: ArrayLike, d_left: ArrayLike, d_right: ArrayLike, wheel_base: float
) -> WheelTruthRatios:
    """The least-squares ratios of the ground truth's motion to the wheels' (module
    docstring). ``t`` (N + 1,) s, not decreasing; ``gt`` (N + 1, 3); ``d_left``,
    ``d_right`` (N,) m; ``wheel_base`` m.

    >>> t = np.linspace(0.0, 10.0, 101); d = np.full(100, 0.01)
    >>> gt = np.zeros((101, 3)); gt[:, 0] = np.linspace(0.0, 0.5, 101)  # half the wheels'
    >>> r = wheel_truth_ratios(t, gt, d, d, 0.2)
    >>> round(r.distance, 12), r.turn, r.turn_degrees, r.turn_reverse  # no turn to compare
    (0.5, None, None, None)
    """
    tt, g = as_finite(t, "t"), as_finite(gt, "gt")
    dl, dr = as_finite(d_left, "d_left"), as_finite(d_right, "d_right")
    b = as_positive_scalar(wheel_base, "wheel_base")
    n = dl.shape[0] if dl.ndim == 1 else -1
    if n < 1 or dr.shape != (n,) or tt.shape != (n + 1,) or g.shape != (n + 1, 3):
        raise OdokitInputError(
            "Expected `t` (N + 1,), `gt` (N + 1, 3), `d_left` and `d_right` (N,) with N >= 1, "
            f"got {tt.shape}, {g.shape}, {dl.shape}, {dr.shape}"
        )
    if np.any(np.diff(tt) < 0):
        k = int(np.argmax(np.diff(tt) < 0)) + 1
        raise OdokitInputError(f"Expected `t` not to decrease, got t[{k}] < t[{k - 1}]")
    j = np.floor((tt - tt[0]) / WINDOW)
    e = np.r_[0, np.flatnonzero(np.diff(j)) + 1, n]
    e = e[np.r_[True, np.diff(e) > 0]]  # the last sample starts no window of its own
    cl, cr = np.r_[0.0, np.cumsum(dl)], np.r_[0.0, np.cumsum(dr)]
    dist_w = np.abs(np.diff(cl[e] + cr[e])) / 2
    turn_w = np.diff(cr[e] - cl[e]) / b
    dist_g = np.hypot(*np.diff(g[e, :2], axis=0).T)
    moving = (dist_w >= MIN_STEP) & (np.abs(turn_w) <= MAX_STEP_TURN)
    turning = np.abs(turn_w) >= MIN_TURN_STEP
    heading = np.unwrap(g[:, 2])  # unwrapped sample by sample, then windowed
    rad = np.diff(heading[e])
    deg = np.diff(np.unwrap(g[:, 2], period=360.0)[e])
    second = np.diff(heading, 2)
    noise = float(np.median(np.abs(second - np.median(second)))) / 0.6745 / 6**0.5 if n > 2 else 0.0
    truth_turning = np.abs(rad) >= max(MIN_TURN_STEP, NOISE_STEPS * 2**0.5 * noise)
    half = np.abs(rad) / 2  # the arc a window's chord subtends: its length chord * x / sin x
    arcs = (dist_w >= MIN_STEP) & (np.abs(turn_w) > MAX_STEP_TURN) & (half > 1e-9) & (half < 1.5)
    arc_g = dist_g.copy()
    arc_g[arcs] *= half[arcs] / np.sin(half[arcs])
    return WheelTruthRatios(
        _ratio(dist_g, dist_w, moving, MIN_DISTANCE),
        _ratio(rad, turn_w, turning, MIN_TURN),
        _ratio(deg, turn_w, turning, MIN_TURN),
        _ratio(turn_w, rad, truth_turning, MIN_TURN),
        _ratio(arc_g, dist_w, arcs, MIN_DISTANCE),
    )


def _distance_cause(r: float) -> str:
    if 50 <= r <= 200 or 500 <= r <= 2000:
        unit = "cm" if r <= 200 else "mm"
        return f"ground-truth positions in {unit}? (give metres)"
    if r < 0.05:  # the counts grow without end: each row's reading is the sum of the last
        return (
            "the wheels read far more than the ground truth: cumulative tick counts read as "
            "increments? (a run's ticks are the increments of each cycle)"
        )
    factor = next((k for k in (2, 4) if abs(max(r, 1 / r) / k - 1) < 0.05), None)
    by = f" (by {factor}: x{factor} encoder decoding?)" if factor else ""
    if r > 1:
        return (
            "the wheels read less than the ground truth: an encoder resolution too high "
            f"(ticks_per_rev, --ticks-per-rev){by} or wheel diameters too small?"
        )
    return (
        "the wheels read more than the ground truth: an encoder resolution too low "
        f"(ticks_per_rev, --ticks-per-rev){by} or wheel diameters too large?"
    )


def _turn_cause(r: float, degrees: bool) -> str:
    if degrees:
        return "headings in degrees? (give radians)"
    if r < 0:
        return "left and right wheels swapped, or a heading that grows clockwise?"
    return (
        "a wheel base not the robot's (wheel_base, --wheel-base) or a wrong encoder "
        "resolution (ticks_per_rev, --ticks-per-rev)?"
    )


def check_wheels_against_truth(
    t: ArrayLike, gt: ArrayLike, d_left: ArrayLike, d_right: ArrayLike, wheel_base: float
) -> WheelTruthRatios:
    """:func:`wheel_truth_ratios`, refusing a distance ratio outside :data:`DISTANCE_BAND` or
    a turn ratio outside :data:`TURN_BAND` with :class:`~odokit.errors.ImplausibleInputError`
    (``quantity`` ``"truth_distance"`` or ``"truth_turn"``, ``value`` the ratio) naming the
    likely mistake: a wrong encoder resolution or wheel diameter, positions in cm or mm,
    headings in degrees, wheels swapped or a clockwise heading, a wrong wheel base.

    >>> t = np.linspace(0.0, 10.0, 101); d = np.full(100, 0.01)
    >>> gt = np.zeros((101, 3)); gt[:, 0] = np.linspace(0.0, 0.5, 101)
    >>> check_wheels_against_truth(t, gt, d, d, 0.2)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    odokit.errors.ImplausibleInputError: the ground truth moves 0.5 times the distance ...
    """
    r = wheel_truth_ratios(t, gt, d_left, d_right, wheel_base)
    found = []
    if r.distance is not None and not DISTANCE_BAND[0] <= r.distance <= DISTANCE_BAND[1]:
        what = f"the ground truth moves {r.distance:.3g} times the distance the wheels give"
        found.append(("truth_distance", what, _distance_cause(r.distance), r.distance))
    turned = r.turn if r.turn is not None else 1 / r.turn_reverse if r.turn_reverse else None
    arc = r.arc_distance
    if (  # a scale of both the arcs' distance and the turn: the wheels', not a skid's
        r.distance is None
        and arc is not None
        and turned is not None
        and not DISTANCE_BAND[0] <= arc <= DISTANCE_BAND[1]
        and abs(arc / turned - 1) < UNIFORM
    ):
        what = (
            f"the ground truth moves {arc:.3g} times the distance the wheels give on its arcs "
            f"and turns {turned:.3g} times their angle"
        )
        found.append(("truth_distance", what, _distance_cause(arc), arc))
    lo, hi = DEGREES
    degrees = r.turn_degrees is not None and lo <= r.turn_degrees <= hi
    if r.turn is not None and (degrees or not TURN_BAND[0] <= r.turn <= TURN_BAND[1]):
        shown = r.turn_degrees if degrees and r.turn_degrees is not None else r.turn
        what = f"the ground truth turns {shown:.3g} times the angle the wheels give"
        found.append(("truth_turn", what, _turn_cause(r.turn, degrees), shown))
    back = r.turn_reverse
    if r.turn is None and back is not None and not 1 / TURN_BAND[1] <= back <= 1 / TURN_BAND[0]:
        what = f"the ground truth turns where the wheels do not (their turn {back:.3g} times its)"
        why = (
            "headings in degrees? (give radians)"
            if abs(back) < 0.1
            else "left and right wheels swapped, or a heading that grows clockwise?"
            if back < 0
            else "not the ground truth of this run, or a wrong wheel base (wheel_base)?"
        )
        found.append(("truth_turn", what, why, back))
    if found:  # the distance first: a wrong resolution moves both, and it says which
        quantity, detail, why, value = found[0]
        raise ImplausibleInputError(f"{detail}: {why}", None, quantity, detail, value)
    return r

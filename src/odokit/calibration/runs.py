"""What calibration needs of a run: ground truth and encoder ticks at the same instants.

Any object with these four attributes will do (a structural protocol): the OptiOdom reader's
runs (:class:`odokit.io.optiodom.OptiOdomRun`), or a user's own recordings. Shapes: ``t``
(N + 1,) s; ``gt`` (N + 1, 3) ground-truth poses ``[x, y, theta]`` in a world frame, the
heading accumulated (not wrapped); ``ticks_left``, ``ticks_right`` (N,) tick increments of
each sample (the cycle ending at ``t[1:]``).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from odokit.core.checks import FloatArray, as_finite, quoted
from odokit.core.robot import DiffDrive
from odokit.core.stats import GROUND_TRUTH_SIGMA
from odokit.core.wheel_truth import check_wheels_against_truth
from odokit.errors import ImplausibleInputError, OdokitInputError

__all__ = [
    "GROUND_TRUTH_SIGMA",
    "START_VELOCITY_SAMPLES",
    "RunWithTruth",
    "as_gt_sigma",
    "check_distinct",
    "check_gt_position",
    "check_robot",
    "check_runs",
    "run_kind",
    "run_label",
    "start_velocity",
    "total_turn",
    "wheel_distances",
]

# Positions farther than this from the origin are not a ground truth any calibration can use
# (m): UTM coordinates (up to 1e7 m) fit; 1e160 would overflow every squared error.
MAX_GT_POSITION = 1e8
# A run whose ground truth moves more than this (m, or rad of heading) while every tick
# count is zero has a failed encoder: its errors would be the whole motion.
FAILED_ENCODER_MOTION = 0.05

# GROUND_TRUTH_SIGMA (from odokit.core.stats, re-exported here): the ground truth's own
# pose error, x, y (m), theta (rad), the default wherever a ground truth meets odometry.

# The velocity of a run's start, m_0, is the ground truth's over its first this many samples.
START_VELOCITY_SAMPLES = 2


class RunWithTruth(Protocol):
    """A run with ground truth (module docstring)."""

    @property
    def t(self) -> FloatArray: ...

    @property
    def gt(self) -> FloatArray: ...

    @property
    def ticks_left(self) -> FloatArray: ...

    @property
    def ticks_right(self) -> FloatArray: ...


def wheel_distances(run: RunWithTruth, robot: DiffDrive) -> tuple[FloatArray, FloatArray]:
    """The run's per-sample wheel distances under ``robot``'s geometry, m."""
    return robot.wheel_distances(run.ticks_left, run.ticks_right)


def start_velocity(run: RunWithTruth) -> FloatArray:
    """The ground truth's velocity at the run's start, ``m_0``, shape (3,), m/s and rad/s
    (world frame: the GT's start frame): over its first :data:`START_VELOCITY_SAMPLES`
    samples; zero for a run whose first samples do not advance in time.

    A start-clock offset ``tau`` between ground truth and encoders moves the GT's origin by
    ``m_0 tau`` (:mod:`odokit.calibration.error_fit`, :mod:`odokit.calibration.validation`).
    """
    t, gt = np.asarray(run.t, float), np.asarray(run.gt, float)
    j = min(START_VELOCITY_SAMPLES, t.size - 1)
    dt = t[j] - t[0]
    if not dt > 0:
        return np.zeros(3)
    out: FloatArray = (gt[j] - gt[0]) / dt
    return out


def run_kind(set_kind: str, run: RunWithTruth) -> str:
    """The kind of a run for per-kind tables and fits: the set's kind (``square``,
    ``circular``, ...), except that a run of an ``ivanjko`` set is a ``line`` or, when its
    net GT heading change exceeds pi/2 (a turn on the spot), a ``turn`` (a run of no set
    kind, a plain CSV run: :func:`odokit.calibration.motions.kind_of_run`)."""
    if set_kind != "ivanjko":
        return set_kind
    return "turn" if abs(total_turn(run)) > 0.5 * math.pi else "line"


def total_turn(run: RunWithTruth) -> float:
    """The ground truth's heading change over the run, rad, its heading unwrapped (one kept
    in (-pi, pi] turns as far): positive counter-clockwise."""
    heading = np.unwrap(np.asarray(run.gt, dtype=float)[:, 2])
    return float(heading[-1] - heading[0])


def check_distinct(runs: Sequence[tuple[str, RunWithTruth]], name: str = "runs") -> None:
    """Refuse a run given twice among ``runs`` (``(where, run)`` pairs), under another name
    too: its samples equal (the same run twice fakes a between-set spread of 0, or weighs
    twice)."""
    seen: dict[bytes, str] = {}
    for where, r in runs:
        parts = (r.t, r.gt, r.ticks_left, r.ticks_right)
        key = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in parts)).digest()
        here = run_label(where, r)
        if key in seen:
            raise OdokitInputError(
                f"Expected each run once in `{name}`, got {here} equal to {seen[key]} (the "
                "same run twice fakes a between-set spread of 0)"
            )
        seen[key] = here


def check_runs(
    runs: object, name: str = "runs", robot: DiffDrive | None = None
) -> list[RunWithTruth]:
    """``runs`` as a list, each run checked against the protocol (module docstring):
    the four attributes present, finite, of shapes (N + 1,), (N + 1, 3), (N,), (N,) with
    N >= 1; the ground truth's positions within :data:`MAX_GT_POSITION` of the origin; and
    not a failed encoder (every tick zero while the ground truth moves more than
    :data:`FAILED_ENCODER_MOTION`). With ``robot``, its wheels agree with the ground truth
    as any calibration needs (:func:`~odokit.core.wheel_truth.check_wheels_against_truth`:
    not a wrong encoder resolution, headings in degrees, wheels swapped). Raises
    :class:`OdokitInputError` naming the run and the attribute."""
    if isinstance(runs, str | bytes) or not isinstance(runs, Sequence):
        raise OdokitInputError(
            f"Expected `{name}` to be a sequence of runs with ground truth, got "
            f"{type(runs).__name__}"
        )
    for i, r in enumerate(runs):
        where = f"{name}[{i}]"
        missing = [a for a in ("t", "gt", "ticks_left", "ticks_right") if not hasattr(r, a)]
        if missing:
            raise OdokitInputError(
                f"Expected `{where}` to be a run with t, gt, ticks_left and ticks_right, got "
                f"{type(r).__name__} without {', '.join(missing)}"
            )
        gt = as_finite(r.gt, f"{where}.gt")
        n = gt.shape[0] - 1 if gt.ndim == 2 else -1
        if gt.ndim != 2 or gt.shape[1] != 3 or n < 1:
            raise OdokitInputError(
                f"Expected `{where}.gt` to have shape (N + 1, 3) with N >= 1, got {gt.shape}"
            )
        for attr, shape in (("t", (n + 1,)), ("ticks_left", (n,)), ("ticks_right", (n,))):
            arr = as_finite(getattr(r, attr), f"{where}.{attr}")
            if arr.shape != shape:
                raise OdokitInputError(
                    f"Expected `{where}.{attr}` to have shape {shape} (gt has {n + 1} rows), "
                    f"got {arr.shape}"
                )
        _check_motion(r, gt, where)
        if robot is not None:
            _check_agreement(r, robot, where)
    return list(runs)


def check_gt_position(gt: FloatArray, where: str) -> None:
    """Refuse a ground truth (N + 1, 3) with a position beyond :data:`MAX_GT_POSITION`."""
    far = np.flatnonzero(np.any(np.abs(gt[:, :2]) > MAX_GT_POSITION, axis=1))
    if far.size:
        raise OdokitInputError(
            f"Expected `{where}.gt` positions within {MAX_GT_POSITION:.0e} m of the origin, "
            f"got {np.abs(gt[far[0], :2]).max():.3g} m at row {int(far[0])}: not a pose in "
            "metres (check the units)"
        )


def _check_motion(run: RunWithTruth, gt: FloatArray, where: str) -> None:
    check_gt_position(gt, where)
    moved = max(
        float(np.max(np.hypot(*(gt[:, :2] - gt[0, :2]).T))),
        float(np.max(np.abs(gt[:, 2] - gt[0, 2]))),
    )
    idle = not np.any(np.asarray(run.ticks_left)) and not np.any(np.asarray(run.ticks_right))
    if idle and moved > FAILED_ENCODER_MOTION:
        raise OdokitInputError(
            f"Expected `{where}` to have encoder ticks: every tick count is zero while its "
            f"ground truth moves {moved:.3g} (m or rad), a failed encoder; leave the run out"
        )


def run_label(where: str, run: object) -> str:
    """A run named by its place in the arguments and, if it has them, its file or name."""
    name = getattr(run, "path", None) or getattr(run, "name", None)
    return where + (f" ({name})" if isinstance(name, str) else "")


def _check_agreement(run: RunWithTruth, robot: DiffDrive, where: str) -> None:
    dl, dr = wheel_distances(run, robot)
    try:
        check_wheels_against_truth(run.t, run.gt, dl, dr, robot.wheel_base)
    except ImplausibleInputError as exc:
        raise ImplausibleInputError(
            f"`{run_label(where, run)}`: {exc}", None, exc.quantity, exc.detail, exc.value
        ) from None
    except OdokitInputError as exc:  # its times decrease
        raise OdokitInputError(f"`{run_label(where, run)}`: {exc}") from None


def check_robot(robot: object, name: str = "robot") -> DiffDrive:
    """``robot`` if it is a :class:`DiffDrive`, else :class:`OdokitInputError`."""
    if not isinstance(robot, DiffDrive):
        raise OdokitInputError(f"Expected `{name}` to be a DiffDrive, got {type(robot).__name__}")
    return robot


# the standard deviations of a pose's error that are read (x, y in m, theta in rad): a
# micrometre to a kilometre. No ground truth or fix is better than a micrometre, and
# below it a variance (1e-12) is lost beside the others of a covariance (a clock's 1e-4
# m^2, say: the covariance scored turns singular); above a kilometre, covariances
# overflow when multiplied. docs/errors.md
SIGMA_RANGE = (1e-6, 1e3)


def as_gt_sigma(value: object, name: str = "gt_sigma", positive: bool = False) -> FloatArray:
    """Pose standard deviations ``(sx, sy, stheta)`` (m, m, rad): three finite numbers, each
    0 (an exact ground truth; not with ``positive``) or in :data:`SIGMA_RANGE`."""
    arr = as_finite(value, name)  # type: ignore[arg-type]
    lo, hi = SIGMA_RANGE
    inside = (arr >= lo) & (arr <= hi)
    ok = arr.shape == (3,) and bool(np.all(inside | ((arr == 0) & (not positive))))
    if not ok:
        zero = "" if positive else "0 or "
        raise OdokitInputError(
            f"Expected `{name}` to be three standard deviations (x, y in m, theta in rad), "
            f"each {zero}in {lo:g}..{hi:g}, got {quoted(value)}"
        )
    return arr

"""Which kinds of motion a set of runs holds: straight lines, arcs and turns on the spot.

The error model predicts a covariance for every motion, but a run set only shows the fit
some of them: UMBmark's squares hold lines and turns on the spot and no arc, so the two
wheels' constants are seen only through their sum (the turns and the lines' headings), and
nothing in them tells an arc's heading variance, which weighs each wheel by its own
distance. :func:`coverage` says which of the five representative motions (:data:`MOTIONS`)
the runs hold, and in how many runs, before any fit.

Classification (wheel distances of the nominal geometry):

1. **Turns on the spot**: windows of :data:`SPOT_WINDOW` samples in which the wheels turn in
   opposite senses or the inner one moves at most a ninth of the outer one
   (``|d_R - d_L| >= 0.8 (|d_L| + |d_R|)``: a turning radius below 0.625 wheel bases); their
   heading change is counted, left (counter-clockwise) or right.
2. **Lines and arcs**: the other moving windows, joined into stretches and cut into pieces
   of :data:`PIECE_LENGTH` metres of travel (the remainder kept if at least a quarter of
   that), so that a controller's weaving about a straight line (the bundled squares' legs
   swing +-0.06 rad with a period of about 0.6 m) averages out. A piece is an arc if
   ``|sum d_R - sum d_L| >= 0.05 (sum |d_L| + sum |d_R|)`` (a radius of at most 10 wheel
   bases; its net heading change counted, left or right), else a line (its length counted).
3. A run **holds** a motion if it has at least :data:`MIN_AMOUNT` of it (0.5 m of line, a
   quarter turn of arc or of turn on the spot, each sense apart); a motion is **covered**
   when at least :data:`MIN_RUNS` runs hold it: a variance is seen through the scatter of
   independent runs, and fewer than three show none.

The thresholds were fixed before looking at any score, from the geometry of the motions
(radii in wheel bases) and from the bundled December runs' weaving only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from odokit.calibration.runs import (
    RunWithTruth,
    check_robot,
    check_runs,
    run_kind,
    wheel_distances,
)
from odokit.core.robot import DiffDrive

__all__ = [
    "MIN_AMOUNT",
    "MIN_RUNS",
    "MOTIONS",
    "PIECE_LENGTH",
    "SPOT_WINDOW",
    "Coverage",
    "MotionContent",
    "coverage",
    "covered_by",
    "kind_of_run",
    "motion_content",
]

MOTIONS = ("line", "arc_left", "arc_right", "spot_left", "spot_right")
# what a motion is, in words, and how to record it (for the messages)
DESCRIPTION = {
    "line": "straight lines",
    "arc_left": "arcs turning left",
    "arc_right": "arcs turning right",
    "spot_left": "turns on the spot to the left",
    "spot_right": "turns on the spot to the right",
}
RECORD = {
    "line": "straight lines of a metre or more",
    "arc": "circles driven both ways (arcs of radius under 10 wheel bases)",
    "spot": "turns on the spot both ways",
}
SPOT_WINDOW = 5  # samples (0.25 s at 20 Hz)
SPOT_RATIO = 0.8  # |d_R - d_L| / (|d_L| + |d_R|) at or above it: a turn on the spot
ARC_RATIO = 0.05  # ... at or above it over a piece: an arc (radius <= 10 wheel bases)
PIECE_LENGTH = 1.0  # m of travel per line-or-arc piece
MIN_AMOUNT = {
    "line": 0.5,  # m
    "arc_left": 0.5 * math.pi,  # rad
    "arc_right": 0.5 * math.pi,
    "spot_left": 0.5 * math.pi,
    "spot_right": 0.5 * math.pi,
}
MIN_RUNS = 3


@dataclass(frozen=True)
class MotionContent:
    """How much of each motion one run holds: ``line`` in m, the others in rad."""

    line: float
    arc_left: float
    arc_right: float
    spot_left: float
    spot_right: float

    def amounts(self) -> dict[str, float]:
        return {m: float(getattr(self, m)) for m in MOTIONS}

    def holds(self) -> tuple[str, ...]:
        """The motions of which the run has at least :data:`MIN_AMOUNT`."""
        return tuple(m for m, v in self.amounts().items() if v >= MIN_AMOUNT[m])

    @property
    def label(self) -> str:
        """``line``, ``arc``, ``turn`` (on the spot) or ``mixed``: what the run holds."""
        held = {m.split("_")[0] for m in self.holds()}
        if len(held) == 1:
            return {"line": "line", "arc": "arc", "spot": "turn"}[held.pop()]
        return "mixed" if held else "none"


def _spot(dl: np.ndarray, dr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per window of SPOT_WINDOW samples: the sums of d_L, d_R and whether it is a spot turn."""
    n = -(-dl.size // SPOT_WINDOW) * SPOT_WINDOW
    pad = n - dl.size
    lw = np.pad(dl, (0, pad)).reshape(-1, SPOT_WINDOW).sum(axis=1)
    rw = np.pad(dr, (0, pad)).reshape(-1, SPOT_WINDOW).sum(axis=1)
    travel = np.abs(lw) + np.abs(rw)
    spot = (travel > 0) & (np.abs(rw - lw) >= SPOT_RATIO * travel)
    return np.stack([lw, rw]), spot


def motion_content(run: RunWithTruth, robot: DiffDrive) -> MotionContent:
    """The run's lines, arcs and turns on the spot (module docstring)."""
    r = check_runs([run], "run")[0]
    rb = check_robot(robot)
    dl, dr = wheel_distances(r, rb)
    (lw, rw), spot = _spot(np.asarray(dl, float), np.asarray(dr, float))
    turn = (rw - lw) / rb.wheel_base
    spot_left = float(np.sum(turn[spot & (turn > 0)]))
    spot_right = float(-np.sum(turn[spot & (turn < 0)]))
    line = arc_left = arc_right = 0.0
    moving = (np.abs(lw) + np.abs(rw) > 0) & ~spot
    pieces: list[tuple[float, float, float]] = []  # (sum dl, sum dr, travel) per piece
    acc = [0.0, 0.0, 0.0]
    for i in range(lw.size):
        if not moving[i]:  # a stretch ends
            pieces.append((acc[0], acc[1], acc[2]))
            acc = [0.0, 0.0, 0.0]
            continue
        acc[0] += lw[i]
        acc[1] += rw[i]
        acc[2] += 0.5 * (abs(lw[i]) + abs(rw[i]))
        if acc[2] >= PIECE_LENGTH:
            pieces.append((acc[0], acc[1], acc[2]))
            acc = [0.0, 0.0, 0.0]
    pieces.append((acc[0], acc[1], acc[2]))
    for sl, sr, travel in pieces:
        if travel < 0.25 * PIECE_LENGTH:
            continue
        if abs(sr - sl) >= ARC_RATIO * 2.0 * travel:
            th = (sr - sl) / rb.wheel_base
            if th > 0:
                arc_left += th
            else:
                arc_right -= th
        else:
            line += travel
    return MotionContent(line, arc_left, arc_right, spot_left, spot_right)


@dataclass(frozen=True)
class Coverage:
    """Which representative motions a run set covers (module docstring).

    ``runs_holding``: motion -> how many runs hold it; ``missing``: the motions held by fewer
    than :data:`MIN_RUNS` runs; ``contents``: each run's :class:`MotionContent`.
    """

    runs_holding: dict[str, int]
    missing: tuple[str, ...]
    contents: tuple[MotionContent, ...]

    @property
    def covered(self) -> bool:
        return not self.missing

    def lack(self) -> str:
        """What the runs lack and what to record, in words ('' when covered)."""
        if not self.missing:
            return ""
        parts, record = [], []
        for family in ("line", "arc", "spot"):
            gone = [m for m in self.missing if m.startswith(family)]
            if not gone:
                continue
            held = " and ".join(
                f"{self.runs_holding[m]} {m.split('_')[1]}"
                if "_" in m
                else str(self.runs_holding[m])
                for m in gone
            )
            name = {"line": "straight lines", "arc": "arcs", "spot": "turns on the spot"}[family]
            parts.append(f"{name} (runs holding them: {held}; {MIN_RUNS} needed)")
            record.append(RECORD[family])
        return f"the runs lack {' and '.join(parts)}: record {' and '.join(record)}"

    def as_dict(self) -> dict[str, object]:
        return {
            "runs_holding": dict(self.runs_holding),
            "missing": list(self.missing),
            "min_runs": MIN_RUNS,
            "min_amount": dict(MIN_AMOUNT),
        }


def coverage(runs: Sequence[RunWithTruth], robot: DiffDrive) -> Coverage:
    """Which of :data:`MOTIONS` at least :data:`MIN_RUNS` of ``runs`` hold (runs whose wheels
    disagree with their ground truth refused first: what they hold is not what they show)."""
    contents = tuple(motion_content(r, robot) for r in check_runs(runs, robot=robot))
    return covered_by(contents)


def covered_by(contents: Sequence[MotionContent]) -> Coverage:
    """The :class:`Coverage` of runs holding ``contents``."""
    holding = {m: sum(m in c.holds() for c in contents) for m in MOTIONS}
    missing = tuple(m for m in MOTIONS if holding[m] < MIN_RUNS)
    return Coverage(holding, missing, tuple(contents))


def kind_of_run(set_kind: str, run: RunWithTruth, robot: DiffDrive) -> str:
    """:func:`~odokit.calibration.runs.run_kind`, and for a run of no set kind (``"run"``, a
    plain CSV run) what it holds: ``line``, ``arc``, ``turn``, ``mixed`` or ``none`` (a run
    holding no motion odokit tells apart: :attr:`MotionContent.label`)."""
    return motion_content(run, robot).label if set_kind == "run" else run_kind(set_kind, run)

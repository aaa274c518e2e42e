"""Do the runs determine the robot's error model? The decision behind a calibrated robot file.

A robot file promises a covariance on every motion the robot will make, so the question is
asked of those motions, not of each constant: ``k_left`` alone may be unknown while the sum
that the turns and the lines depend on is well known. Three checks, in this order; the first
that fails is the reason (one line, naming what to record):

1. **The kinds of motion** (:mod:`odokit.calibration.motions`): straight lines, arcs both
   ways and turns on the spot both ways, each held by at least three runs. The model ties
   them together (the same wheel constants give every motion's covariance), so a fit on some
   kinds predicts the others with a confidence only the model's form provides: UMBmark's
   squares see the wheels' constants through their sum only, and an arc weighs each wheel by
   its own distance. A kind the runs lack is not vouched for, whatever the information says.
2. **Every interval bounded**: each robot term of the model (and the geometry, by
   :attr:`~odokit.calibration.trajectory.TrajectoryCalibration.determined`) must have a
   finite upper end (a profile interval that reaches no upper bound: the term is not
   determined at all). A lower end at zero is allowed: a variance may be consistent with 0.
3. **The predicted covariance on representative motions** (:func:`representative_motions`:
   a line of 10 wheel bases, a full circle of radius 2.5 wheel bases each way, a full turn
   on the spot each way). For each, the end-pose variances ``s_c = sum_j v_j u_jc`` (start
   frame: ``x`` along the start heading, ``y``, heading; ``u_jc`` the unit response of robot
   term ``j``) and their standard errors ``sqrt(u_c^T Cov(v) u_c)``, ``Cov(v) = 2 F^-1`` from
   the fit's expected information ``F`` of all its variances (derivation 10 of
   :mod:`odokit.calibration.error_fit`: the nuisance variances' uncertainty included).
   The relative half-width ``1.96 se(s_c) / s_c`` of each must not exceed
   :data:`MAX_RELATIVE_HALF_WIDTH` = 1; a direction the information does not reach at all
   (an eigenvalue below 1e-10 of the largest, scaled by the diagonal) is infinitely wide.
   Components that no term of the model moves (a spot turn's position under wheel noise
   alone) are not judged.

Why 1: at a relative half-width of 1 the interval of a predicted variance reaches zero, so
the runs could not tell the variance from nothing: the parameter is no better known than its
size. Below it, a truth at the interval's upper end (twice the estimate) on one axis still
puts 87.9 % of the end poses inside the 95 % region (simulated, chi-square with 3 degrees of
freedom), above the 85 % that a kind of run must reach for the file to be honest
(docs/calibration.md). The threshold was fixed from this reasoning, before any score; on the
December runs the widest predicted variance is 0.55 (a spot turn's position, with every kind
of run) and 0.76 (an arc's heading, squares only, which check 1 refuses).

What a conservative model (the upper ends of the intervals, ``calibrate_robot(conservative=
True)``) can stand in for: check 3 only. Upper ends widen what the runs measured; they do
not bound a kind of motion the runs never showed (the squares' conservative file was not
honest on circles: docs/calibration.md), nor a term with no upper end. Checks 1 and 2 are
therefore :attr:`Identifiability.fatal`.

:func:`check_runs_suffice` asks the same before any fit: the kinds of motion, and the information at
typical values (wheel constants and ``turn_along`` 1e-3, GT noise from its scatter at rest).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from odokit.calibration.error_fit._blocks import ROBOT_TERMS, build_block, unit_sources
from odokit.calibration.error_fit._fit import ErrorModelFit
from odokit.calibration.error_fit._likelihood import SCALE, Data, stack
from odokit.calibration.error_fit._optimize import information, start_values
from odokit.calibration.error_fit._select import model_of
from odokit.calibration.motions import Coverage, coverage
from odokit.calibration.runs import RunWithTruth, check_distinct, check_robot, check_runs
from odokit.calibration.trajectory import TrajectoryCalibration
from odokit.core.checks import FloatArray
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.robot import DiffDrive

__all__ = [
    "COMPONENTS",
    "MAX_RELATIVE_HALF_WIDTH",
    "Identifiability",
    "MotionWidth",
    "check_runs_suffice",
    "judge",
    "prediction_widths",
    "representative_motions",
]

MAX_RELATIVE_HALF_WIDTH = 1.0
COMPONENTS = ("x", "y", "heading")
_Z95 = 1.959963984540054
_NULL = 1e-10  # eigenvalue of the diagonally scaled information below which: not reached
_SAMPLES = 100  # samples per representative motion
# typical values of the quick check before a fit (SI units, standard deviations)
PRIOR = {"k_left": 1e-3, "k_right": 1e-3, "turn_along": 1e-3}
_MOTION_WORDS = {
    "line": "a straight line",
    "arc_left": "an arc turning left",
    "arc_right": "an arc turning right",
    "spot_left": "a turn on the spot to the left",
    "spot_right": "a turn on the spot to the right",
}
_RECORD = {
    "line": "more straight lines",
    "arc_left": "more circles driven both ways",
    "arc_right": "more circles driven both ways",
    "spot_left": "more turns on the spot both ways",
    "spot_right": "more turns on the spot both ways",
}


def representative_motions(wheel_base: float) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Wheel distances of the motions judged (module docstring), ``_SAMPLES`` samples each."""
    b = float(wheel_base)
    n = _SAMPLES
    radius, turn = 2.5 * b, 2.0 * math.pi
    inner, outer = (radius - 0.5 * b) * turn / n, (radius + 0.5 * b) * turn / n
    spot = 0.5 * b * turn / n
    wheels = {
        "line": (10.0 * b / n, 10.0 * b / n),
        "arc_left": (inner, outer),
        "arc_right": (outer, inner),
        "spot_left": (-spot, spot),
        "spot_right": (spot, -spot),
    }
    return {k: (np.full(n, dl), np.full(n, dr)) for k, (dl, dr) in wheels.items()}


@dataclass(frozen=True)
class MotionWidth:
    """One predicted end-pose variance of a representative motion and how well it is known.

    ``variance`` in m^2 or rad^2; ``half_width`` the relative half-width of its 95 % interval
    (inf where the information does not reach it); ``terms`` the robot terms that move it,
    largest share of its uncertainty first."""

    motion: str
    component: str
    variance: float
    half_width: float
    terms: tuple[str, ...]

    def as_dict(self) -> dict[str, object]:
        return {
            "motion": self.motion,
            "component": self.component,
            "variance": self.variance,
            "half_width": self.half_width if math.isfinite(self.half_width) else None,
            "terms": list(self.terms),
        }


@dataclass(frozen=True)
class Identifiability:
    """The decision (module docstring): ``determined``, and when not, ``reason`` (one line
    saying what the runs lack and what to record) and ``fatal``: whether no conservative
    model can stand in (a kind of motion missing, or a parameter with no bound at all;
    upper interval ends widen what the runs measured, not what they never showed)."""

    determined: bool
    reason: str
    coverage: Coverage
    widths: tuple[MotionWidth, ...]
    threshold: float = MAX_RELATIVE_HALF_WIDTH
    fatal: bool = False

    @property
    def widest(self) -> MotionWidth | None:
        """The widest of :attr:`widths`; of widths equal to 1e-9 (a spot turn's x and y
        variances, equal by symmetry), the first: round-off does not pick."""
        if not self.widths:
            return None
        top = max(w.half_width for w in self.widths)
        return next(w for w in self.widths if w.half_width >= top * (1.0 - 1e-9))

    def as_dict(self) -> dict[str, object]:
        return {
            "determined": self.determined,
            "reason": self.reason,
            "threshold": self.threshold,
            "fatal": self.fatal,
            "coverage": self.coverage.as_dict(),
            "widths": [w.as_dict() for w in self.widths],
        }


def _unit_responses(wheel_base: float, terms: Sequence[str]) -> dict[str, FloatArray]:
    """Motion -> (len(terms), 3) end-pose variances of each robot term at unit scale (zeros
    for the nuisance terms, which are not the robot's)."""
    src = unit_sources()
    out = {}
    for name, (dl, dr) in representative_motions(wheel_base).items():
        rows = []
        for k in terms:
            if k in src:
                res = dead_reckon(dl, dr, wheel_base, noise=src[k], engine="numpy")  # type: ignore[arg-type]
                rows.append(np.diag(res.cov))
            else:
                rows.append(np.zeros(3))
        out[name] = np.array(rows)
    return out


def _variance_cov(info: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``2 F^-1`` (variances; l = -(-2 l) / 2) on the directions the information reaches, and
    a basis of the directions it does not (scaled by the diagonal first)."""
    d = np.sqrt(np.maximum(np.diag(info), 0.0))
    d = np.where(d > 0, d, 1.0)
    fs = info / np.outer(d, d)
    lam, vec = np.linalg.eigh(0.5 * (fs + fs.T))
    top = float(lam.max()) if lam.size else 0.0
    ok = lam > _NULL * top if top > 0 else np.zeros(lam.size, bool)
    inv = (vec[:, ok] / lam[ok]) @ vec[:, ok].T
    cov = 2.0 * inv / np.outer(d, d)
    null = vec[:, ~ok] / d[:, None]
    return cov, null


def _reached(u: FloatArray, null: FloatArray) -> bool:
    """Whether ``u . v`` is blind to every direction ``n`` the information does not reach."""
    if null.size == 0:
        return True
    dots = np.abs(null.T @ u)
    return bool(np.all(dots <= 1e-6 * np.linalg.norm(u) * np.linalg.norm(null, axis=0)))


def prediction_widths(
    data: Data, terms: Sequence[str], sd: dict[str, float], wheel_base: float
) -> tuple[MotionWidth, ...]:
    """The representative motions' predicted variances and their relative half-widths
    (module docstring, check 3), for a model of ``terms`` at standard deviations ``sd``."""
    model = model_of(terms)
    free = list(model.free)
    var = {k: sd.get(k, 0.0) ** 2 for k in free}
    info = information(data, model, var)
    if info is None:  # a singular V: nothing is reached
        cov, null = np.zeros((len(free), len(free))), np.eye(len(free))
    else:
        cov, null = _variance_cov(info)
    v = np.array([var[k] for k in free])
    out = []
    for motion, units in _unit_responses(wheel_base, free).items():
        for c, comp in enumerate(COMPONENTS):
            u = units[:, c]
            scale = float(np.max(np.abs(u))) if u.size else 0.0
            if scale <= 0.0:
                continue  # no term of the model moves it
            s = float(v @ u)
            share = u * (cov @ u)
            se = math.sqrt(max(float(u @ cov @ u), 0.0))
            hw = _Z95 * se / s if s > 0 and _reached(u, null) else math.inf
            moved = [
                free[j] for j in np.argsort(-np.abs(share)) if u[j] != 0 and free[j] in ROBOT_TERMS
            ]
            out.append(MotionWidth(motion, comp, s, hw, tuple(moved)))
    return tuple(out)


def _blocks_data(runs: Sequence[RunWithTruth], robot: DiffDrive) -> Data:
    return stack([build_block(r, robot) for r in runs], None)


def _decide(
    cover: Coverage,
    widths: tuple[MotionWidth, ...],
    unbounded: Sequence[str],
    threshold: float,
) -> Identifiability:
    if not cover.covered:
        return Identifiability(False, cover.lack(), cover, widths, threshold, fatal=True)
    if unbounded:
        reason = (
            f"{', '.join(unbounded)} not determined (no upper end to the 95 % interval): "
            "record more runs of every kind (lines, circles both ways, turns on the spot "
            "both ways)"
        )
        return Identifiability(False, reason, cover, widths, threshold, fatal=True)
    bad = [w for w in widths if not w.half_width <= threshold]
    if bad:
        w = max(bad, key=lambda x: x.half_width)
        pct = "no bound" if not math.isfinite(w.half_width) else f"+-{100 * w.half_width:.0f} %"
        comp = "heading" if w.component == "heading" else f"{w.component} position"
        by = f" (through {', '.join(w.terms)})" if w.terms else ""
        reason = (
            f"the {comp} variance predicted after {_MOTION_WORDS[w.motion]} is known to "
            f"{pct} (95 %), more than +-{100 * threshold:.0f} %{by}: record "
            f"{_RECORD[w.motion]}"
        )
        return Identifiability(False, reason, cover, widths, threshold)
    return Identifiability(True, "", cover, widths, threshold)


def judge(
    runs: Sequence[RunWithTruth],
    robot: DiffDrive,
    fit: ErrorModelFit,
    geometry: TrajectoryCalibration | None = None,
    *,
    nominal: DiffDrive | None = None,
    threshold: float = MAX_RELATIVE_HALF_WIDTH,
) -> Identifiability:
    """Whether ``runs`` determine the fitted model ``fit`` (module docstring).

    ``robot``: the geometry the fit used; ``geometry``: the trajectory calibration, if the
    geometry was calibrated on these runs too (its undetermined parameters refuse);
    ``nominal``: the geometry the kinds of motion are read with (default ``robot``).
    """
    checked = check_runs(runs)
    rb = check_robot(robot)
    cover = coverage(checked, nominal or rb)
    unbounded = [
        k for k in fit.terms if k in ROBOT_TERMS and not math.isfinite(fit.intervals[k][1])
    ]
    if geometry is not None:
        unbounded += [k for k, ok in geometry.determined.items() if not ok]
    widths = prediction_widths(_blocks_data(checked, rb), fit.terms, fit.parameters, rb.wheel_base)
    return _decide(cover, widths, unbounded, threshold)


def check_runs_suffice(
    runs: Sequence[RunWithTruth], robot: DiffDrive, *, threshold: float = MAX_RELATIVE_HALF_WIDTH
) -> Identifiability:
    """Before any fit: will ``runs`` suffice? The kinds of motion, then the information at
    typical values (:data:`PRIOR`, the GT noise from its scatter at rest) of the wheel noise,
    ``turn_along`` and the GT noise (module docstring)."""
    rb = check_robot(robot)
    checked = check_runs(runs, robot=rb)
    check_distinct([(f"runs[{i}]", r) for i, r in enumerate(checked)])
    cover = coverage(checked, rb)
    if not cover.covered:
        return Identifiability(False, cover.lack(), cover, (), threshold, fatal=True)
    data = _blocks_data(checked, rb)
    terms = ("k_left", "k_right", "turn_along", "gt_pos", "gt_head")
    start = start_values(data, model_of(terms))
    sd = {k: PRIOR.get(k, math.sqrt(start.get(k, SCALE[k] ** 2))) for k in terms}
    widths = prediction_widths(data, terms, sd, rb.wheel_base)
    return _decide(cover, widths, (), threshold)

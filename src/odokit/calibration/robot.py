"""One calibration of a robot from runs with ground truth: geometry, error model, the
decision whether the runs determine it, and its leave-one-set-out cross-validation.

:func:`calibrate_robot` is the whole main path of ``odokit calibrate robot``:

1. each run's clock offset between ground truth and encoders removed
   (:mod:`odokit.calibration.clock`, estimated with the nominal geometry: the clock fit frees
   the heading and distance scales, so the geometry need not be known);
2. the geometry by trajectory calibration on every run (2 s windows,
   :func:`~odokit.calibration.trajectory.calibrate_trajectory`);
3. the systematic parameters' uncertainty (:func:`~.between_sets.fit_between_sets`,
   one set per recording set; none with fewer than 2 sets that determine the geometry).
   Fewer than :data:`MIN_SETS` such sets raise :class:`~odokit.errors.TooFewSetsError`
   here (too few sets at all: before step 1) unless ``same_conditions``;
4. the error model by maximum likelihood with its forward selection and profile intervals
   (:func:`~odokit.calibration.error_fit.fit_error_model`), the relative ``Sigma_p`` in its
   likelihood (``calibration_cov``: model C, ``docs/research/between_sets/FINDINGS.md``);
5. the identifiability decision (:mod:`odokit.calibration.error_fit.identifiability`): the kinds of
   motion, the intervals, the predicted covariance on representative motions;
6. when determined (or ``conservative``), leave-one-set-out cross-validation
   (:mod:`odokit.calibration.cross_validation`): for each set, steps 2-4 on the other sets
   (the between-set term refitted on them; each set's own trajectory calibration of step 3
   computed once, from the nominal robot, for the whole fit and every fold), and the
   left-out runs' end errors scored against the predicted 95 % region. Per kind of run: the
   share inside and the mean NEES.

``conservative`` writes the upper ends of the robot terms' 95 % intervals instead of the
estimates (and cross-validates that), a deliberately conservative model for runs that hold
every kind of motion but do not determine the predicted covariance well enough (check 3 of
:mod:`~odokit.calibration.error_fit.identifiability`); the result says so, and so does the
file written from it. What upper ends cannot stand in for (a kind of motion the runs lack,
a parameter with no bound: :attr:`Identifiability.fatal`) raises
:class:`~odokit.errors.UndeterminedError`, the lack of a kind before any fit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from odokit.calibration.between_sets import relative_cov, set_calibrations, systematic_term
from odokit.calibration.clock import align_run, estimate_clocks
from odokit.calibration.cross_validation import CrossValidation, KindCV, leave_one_set_out
from odokit.calibration.error_fit import (
    ROBOT_TERMS,
    ErrorModelFit,
    fit_error_model,
)
from odokit.calibration.error_fit.identifiability import Identifiability, judge
from odokit.calibration.gates import (
    MIN_SETS,
    check_stand_in,
    fold_notes,
    overconfident_notes,
    sets_note,
    too_few_sets,
)
from odokit.calibration.motions import coverage, motion_content
from odokit.calibration.runs import RunWithTruth, check_distinct, check_robot, check_runs
from odokit.calibration.trajectory import (
    GEOMETRY_PARAMETERS,
    TrajectoryCalibration,
    calibrate_trajectory,
)
from odokit.core.error_model import ErrorModel, SlipNoise, WheelNoise
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import SystematicUncertainty
from odokit.errors import OdokitInputError

__all__ = [
    "MIN_SETS",
    "CrossValidation",
    "KindCV",
    "RobotCalibration",
    "calibrate_robot",
]  # CrossValidation, KindCV: .cross_validation; MIN_SETS: .gates

Progress = Callable[[str], None]
Window = int | None


@dataclass(frozen=True)
class RobotCalibration:
    """What :func:`calibrate_robot` found (module docstring).

    ``noise`` is the model to write: the fit's, or with ``conservative`` the upper ends of its
    robot terms' intervals. ``systematic`` is the uncertainty of the systematic parameters
    (the robot file's ``[systematic]`` table), None with fewer than 2 sets that determine
    the geometry; ``systematic_note`` says which sets it came from or why there is none,
    ``systematic_sets`` how many (0: none).
    """

    sets: tuple[str, ...]
    runs_per_set: tuple[int, ...]
    days: tuple[str, ...]
    nominal: DiffDrive
    geometry: TrajectoryCalibration
    fit: ErrorModelFit
    identifiability: Identifiability
    noise: WheelNoise | ErrorModel
    conservative: bool
    cross_validation: CrossValidation | None
    systematic: SystematicUncertainty | None = None
    systematic_note: str = ""
    systematic_sets: int = 0

    @property
    def robot(self) -> DiffDrive:
        return self.geometry.robot

    @property
    def determined(self) -> bool:
        return self.identifiability.determined

    def parameters(self) -> dict[str, dict[str, object]]:
        """Every parameter with its uncertainty: the geometry (value, sd), each term of the
        error model (value, 95 % profile interval), and the values written."""
        out: dict[str, dict[str, object]] = {}
        sd = np.sqrt(np.maximum(np.diag(self.geometry.cov), 0.0))
        for k, s in zip(GEOMETRY_PARAMETERS, sd.tolist(), strict=True):
            out[k] = {"value": getattr(self.robot, k), "sd": s, "unit": "m"}
        written = self.noise.parameters()
        for k, v in self.fit.parameters.items():
            lo, hi = self.fit.intervals.get(k, (math.nan, math.nan))
            row: dict[str, object] = {"value": v, "lo": lo, "hi": hi, "unit": _UNITS.get(k, "")}
            if k in ROBOT_TERMS:
                row["written"] = written.get(k, 0.0)
            out[k] = row
        return out

    def as_dict(self) -> dict[str, object]:
        return {
            "sets": list(self.sets),
            "runs_per_set": list(self.runs_per_set),
            "runs": int(sum(self.runs_per_set)),
            "days": list(self.days),
            "nominal": _geometry(self.nominal),
            "robot": _geometry(self.robot),
            "model": [t for t in self.fit.terms if t in ROBOT_TERMS],
            "nuisance": [t for t in self.fit.terms if t not in ROBOT_TERMS],
            "noise": self.noise.parameters(),
            "parameters": self.parameters(),
            "conservative": self.conservative,
            "determined": self.determined,
            "identifiability": self.identifiability.as_dict(),
            "cross_validation": None
            if self.cross_validation is None
            else self.cross_validation.as_dict(),
            "systematic": None if self.systematic is None else self.systematic.as_dict(),
            "systematic_note": self.systematic_note,
            "systematic_sets": self.systematic_sets,
            "geometry": self.geometry.as_dict(),
            "fit": self.fit.as_dict(),
        }

    def provenance(self) -> dict[str, object]:
        """The ``[calibration]`` table of the robot file: the runs and days, the model, every
        parameter with its interval, the decision and the cross-validated shares."""
        widths: dict[str, dict[str, float]] = {}
        for w in self.identifiability.widths:
            widths.setdefault(w.motion, {})[w.component] = w.half_width
        cv = self.cross_validation
        out: dict[str, object] = {
            "method": "odokit calibrate robot",
            "conservative": self.conservative,
            "determined": self.determined,
            "sets": list(self.sets),
            "runs": int(sum(self.runs_per_set)),
            "days": list(self.days),
            "model": [t for t in self.fit.terms if t in ROBOT_TERMS],
            "nuisance": [t for t in self.fit.terms if t not in ROBOT_TERMS],
            "parameters": self.parameters(),
            "between_sets": self.systematic_note,
            "identifiability": {
                "rule": "relative half-width of the 95 % interval of each predicted "
                "end-pose variance (docs/calibration.md)",
                "threshold": self.identifiability.threshold,
                "reason": self.identifiability.reason,
                **widths,
            },
        }
        if cv is not None:
            out["cross_validation"] = cv.as_dict()
        return out


_UNITS = dict(
    k_left="m^1/2", k_right="m^1/2", along="m^1/2", turn_along="m/rad^1/2",
    turn_heading="rad^1/2", gt_pos="m", gt_head="rad", tau="s", mu_tau="s", lever_x="m",
    lever_y="m",
)  # fmt: skip


def _geometry(robot: DiffDrive) -> dict[str, float]:
    return {
        k: float(getattr(robot, k))
        for k in ("wheel_base", *GEOMETRY_PARAMETERS[:2], "ticks_per_rev")
    }


def _check_sets(
    runs_by_set: object, kinds: object, nominal: DiffDrive
) -> tuple[list[str], list[list[RunWithTruth]], list[list[str]] | None]:
    if not isinstance(runs_by_set, Mapping) or not runs_by_set:
        raise OdokitInputError(
            "Expected `runs_by_set` to map set names to runs with ground truth, got "
            f"{type(runs_by_set).__name__ if runs_by_set else 'nothing'}"
        )
    names = [str(k) for k in runs_by_set]
    sets = [check_runs(v, f"runs_by_set[{k!r}]", nominal) for k, v in runs_by_set.items()]
    empty = [n for n, s in zip(names, sets, strict=True) if not s]
    if empty:
        raise OdokitInputError(f"Expected every set to hold runs, got none in {empty[0]!r}")
    check_distinct(
        [
            (f"runs_by_set[{n!r}][{i}]", r)
            for n, s in zip(names, sets, strict=True)
            for i, r in enumerate(s)
        ],
        "runs_by_set",
    )
    if kinds is None:
        return names, sets, None
    if not isinstance(kinds, Mapping) or set(map(str, kinds)) != set(names):
        raise OdokitInputError("Expected `kinds` to give every set of `runs_by_set` its kinds")
    labels = []
    for n, s in zip(names, sets, strict=True):
        k = list(kinds[n])
        if len(k) != len(s):
            raise OdokitInputError(
                f"Expected `kinds[{n!r}]` to hold one kind per run ({len(s)}), got {len(k)}"
            )
        labels.append([str(x) for x in k])
    return names, sets, labels


def _fit(
    runs: Sequence[RunWithTruth],
    robot: DiffDrive,
    kinds: Sequence[str] | None,
    groups: Sequence[str],
    systematic: SystematicUncertainty | None,
    intervals: bool = True,
) -> ErrorModelFit:
    """Step 4: the error model, the systematic term in its likelihood (model C); a fold
    needs no intervals unless it is conservative."""
    cal = None if systematic is None else relative_cov(systematic, robot)
    return fit_error_model(
        runs, robot, kinds=kinds, groups=groups, calibration_cov=cal, intervals=intervals
    )


def conservative_noise(fit: ErrorModelFit) -> WheelNoise | ErrorModel:
    """The upper ends of the 95 % intervals of the fit's robot terms (the others 0)."""
    hi = {}
    for k in ROBOT_TERMS:
        if k in fit.terms:
            top = fit.intervals[k][1]
            if not math.isfinite(top):
                raise OdokitInputError(
                    f"no conservative model: {k} has no upper end to its 95 % interval"
                )
            hi[k] = top
    wheels = WheelNoise(hi.get("k_left", 0.0), hi.get("k_right", 0.0))
    slip = SlipNoise(*(hi.get(k, 0.0) for k in ROBOT_TERMS[2:]))
    return wheels + slip if slip else wheels


def _conservative_fit(fit: ErrorModelFit) -> ErrorModelFit:
    params = dict(fit.parameters)
    params.update(conservative_noise(fit).parameters())
    return replace(fit, parameters={k: v for k, v in params.items() if k in fit.parameters})


def _fold(
    names: Sequence[str],
    sets: Sequence[Sequence[RunWithTruth]],
    nominal: DiffDrive,
    window: int | None,
    own: Mapping[str, TrajectoryCalibration],
    conservative: bool,
    train: Sequence[int],
) -> tuple[ErrorModelFit, DiffDrive]:
    """A fold of step 6: steps 2-4 on the sets ``train``, the between-set term refitted on
    them; the error model without intervals unless ``conservative`` needs their upper ends."""
    runs = [r for j in train for r in sets[j]]
    groups = [names[j] for j in train for _ in sets[j]]
    robot = calibrate_trajectory(runs, nominal, window=window).robot
    unc = systematic_term({names[j]: sets[j] for j in train}, robot, own, window=window)
    fit = _fit(runs, robot, None, groups, unc.uncertainty, intervals=conservative)
    return (_conservative_fit(fit) if conservative else fit), robot


def calibrate_robot(
    runs_by_set: Mapping[str, Sequence[RunWithTruth]],
    nominal: DiffDrive,
    *,
    kinds: Mapping[str, Sequence[str]] | None = None,
    days: Sequence[str] = (),
    window: int | None = 40,
    align_clocks: bool = True,
    conservative: bool = False,
    same_conditions: bool = False,
    cross_validate: bool = True,
    progress: Progress | None = None,
) -> RobotCalibration:
    """Calibrate a robot from sets of runs with ground truth (module docstring).

    Parameters
    ----------
    runs_by_set : mapping of str to sequence of RunWithTruth
        The runs by recording set (the unit of the between-set term and of the CV).
    nominal : DiffDrive
        The nominal geometry (start values, ticks per revolution).
    kinds : mapping of str to sequence of str, optional
        Each run's kind for the CV's table (``square``, ``circular``, ...); default what
        the run holds (:attr:`~odokit.calibration.motions.MotionContent.label`).
    days : sequence of str
        The recording days, for the provenance.
    window : int or None
        The trajectory calibration's window (samples).
    align_clocks, conservative, cross_validate : bool
        Step 1; write (and cross-validate) the upper ends of the robot terms' intervals;
        step 6 (when determined or conservative). ``conservative`` raises
        :class:`~odokit.errors.UndeterminedError` where upper ends cannot stand in
        (module docstring).
    same_conditions : bool
        Calibrate from fewer than :data:`MIN_SETS` recording sets that determine the
        geometry, for a covariance that holds where the calibration's conditions repeat
        (no between-set term, or one from 2 sets). Without it such runs raise
        :class:`~odokit.errors.TooFewSetsError`: too few sets at once, too few that
        determine the geometry right after step 3.
    progress : callable, optional
        Called with a short description before each step.

    Returns
    -------
    RobotCalibration
        Whether or not the runs determine the robot (``determined``; when not, the
        cross-validation is skipped unless ``conservative``).
    """
    nominal = check_robot(nominal, "nominal")
    names, sets, labels = _check_sets(runs_by_set, kinds, nominal)
    say: Progress = progress or (lambda _: None)
    if conservative:  # before the work: what upper interval ends cannot stand in for
        check_stand_in(coverage([r for s in sets for r in s], nominal).lack())
    if len(sets) < MIN_SETS and not same_conditions:
        too_few_sets(f"{len(sets)} recording set{'s' if len(sets) > 1 else ''}")
    if align_clocks:
        say("aligning the clocks")
        sets = [
            [
                align_run(r, c)
                for r, c in zip(s, estimate_clocks(s, nominal, f"runs_by_set[{n!r}]"), strict=True)
            ]
            for n, s in zip(names, sets, strict=True)
        ]
    if labels is None:
        labels = [[motion_content(r, nominal).label for r in s] for s in sets]
    runs = [r for s in sets for r in s]
    groups = [n for n, s in zip(names, sets, strict=True) for _ in s]
    say("trajectory calibration")
    geometry = calibrate_trajectory(runs, nominal, window=window)
    say("between-set uncertainty")
    by_set = dict(zip(names, sets, strict=True))
    own = set_calibrations(by_set, nominal, window=window) if len(sets) > 1 else {}
    term = systematic_term(by_set, geometry.robot, own, window=window)
    if term.sets < MIN_SETS and not same_conditions:
        too_few_sets(sets_note(names, own, term.sets))
    systematic = term.uncertainty
    say("error model")
    fit = _fit(runs, geometry.robot, [k for ks in labels for k in ks], groups, systematic)
    say("identifiability")
    ident = judge(runs, geometry.robot, fit, geometry, nominal=nominal)
    if conservative and ident.fatal:
        check_stand_in(ident.reason)
    noise = conservative_noise(fit) if conservative else fit.noise
    cv = None
    if cross_validate and len(sets) > 1 and (ident.determined or conservative):
        fold = partial(_fold, names, sets, nominal, window, own, conservative)
        cv = leave_one_set_out(names, sets, labels, fold, say)
        cv = replace(cv, notes=fold_notes(names, sets, nominal) + overconfident_notes(cv))
    return RobotCalibration(
        tuple(names),
        tuple(len(s) for s in sets),
        tuple(str(d) for d in days),
        nominal,
        geometry,
        fit,
        ident,
        noise,
        conservative,
        cv,
        systematic,
        term.note,
        term.sets,
    )

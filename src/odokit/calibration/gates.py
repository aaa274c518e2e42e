"""What a robot calibration must show before it is written (the refusals of
:func:`odokit.calibration.robot.calibrate_robot`, each an
:class:`~odokit.errors.UndeterminedError`), and what its cross-validation notes:

* runs from at least :data:`MIN_SETS` recording sets that each determine the geometry
  (:func:`too_few_sets`, a :class:`~odokit.errors.TooFewSetsError`), unless the caller
  accepts a covariance that holds under the calibration's conditions only;
* for a conservative file (upper interval ends), runs it can stand in for
  (:func:`check_stand_in`: not a kind of motion the runs lack, not a term with no bound).

Notes, not refusals (:attr:`~odokit.calibration.cross_validation.CrossValidation.notes`):
a fold that trains without a kind of motion (:func:`fold_notes`: the set left out held the
only runs of it), and a kind the leave-one-set-out shows overconfident beyond doubt
(:func:`overconfident_notes`: the upper end of the Clopper-Pearson 95 % interval of its
share inside below :data:`~odokit.calibration.cross_validation.HONEST_SHARE`). Both were
refusals for a day; on the bundled runs they refused files that were honest on runs they
never saw: two sets of each kind (turns 3 of 8 inside when left out) put 8 of 8 other
December turns and 28 of 28 June turns inside; three sets of one kind each, 10 of 10 and
28 of 28. With few sets of a kind, a fold trains on fewer still and judges more harshly
than the file deserves.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from odokit.calibration.cross_validation import HONEST_SHARE, CrossValidation
from odokit.calibration.motions import covered_by, motion_content
from odokit.calibration.runs import RunWithTruth
from odokit.calibration.trajectory import TrajectoryCalibration
from odokit.core.robot import DiffDrive
from odokit.errors import TooFewSetsError, UndeterminedError

__all__ = [
    "MIN_SETS",
    "check_stand_in",
    "fold_notes",
    "overconfident_notes",
    "sets_note",
    "too_few_sets",
]

# recording sets that must each determine the geometry for a robot that holds beyond the
# calibration's conditions: with 2, each leave-one-set-out fold trains on one set and
# scores a model without the between-set term (a 2-set file: CV 40 % inside, NEES 143)
MIN_SETS = 3


def too_few_sets(note: str) -> None:
    """Refuse runs that cannot show the between-set variation (``same_conditions`` off)."""
    raise TooFewSetsError(
        f"Expected runs in `runs_by_set` from at least {MIN_SETS} recording sets that each "
        f"determine the geometry on their own ({note}): the covariance would assume the "
        "calibration's day, floor and load repeat (give same_conditions=True for a "
        "calibration that holds under its own conditions only)",
        note,
    )


def sets_note(names: Sequence[str], own: Mapping[str, TrajectoryCalibration], used: int) -> str:
    """How many of the sets ``names`` determine the geometry on their own (their own
    calibrations ``own``; ``used``: how many the between-set term came from), and which not."""
    alone = [n for n in names if n in own and all(own[n].determined.values())]
    not_alone = [n for n in names if n not in alone]
    shown = ", ".join(not_alone[:3]) + (
        f" (+{len(not_alone) - 3} more)" if len(not_alone) > 3 else ""
    )
    return (
        f"{used or len(alone)} of {len(names)} recording sets determine the geometry on their "
        f"own; not: {shown or 'none'}"
    )


def fold_notes(
    names: Sequence[str], sets: Sequence[Sequence[RunWithTruth]], robot: DiffDrive
) -> tuple[str, ...]:
    """The folds of the cross-validation that train without a kind of motion (module
    docstring): one note for each set whose leaving out leaves the others lacking one."""
    contents = [[motion_content(r, robot) for r in s] for s in sets]
    notes = []
    for i, name in enumerate(names):
        lack = covered_by([c for j, cs in enumerate(contents) if j != i for c in cs]).lack()
        if lack:
            what = lack.removeprefix("the runs ")
            notes.append(
                f"the fold leaving out {name!r} trains on runs that {what}: its runs' scores "
                "say little of the file (record each kind of motion in at least 2 recording "
                "sets)"
            )
    return tuple(notes)


def overconfident_notes(cv: CrossValidation) -> tuple[str, ...]:
    """A note for each kind the cross-validation shows overconfident beyond doubt."""
    return tuple(
        f"{k.kind}: {k.inside_runs} of {k.runs} inside when left out (the upper "
        f"end of its 95 % interval {100 * k.inside_upper:.0f} %, below "
        f"{100 * HONEST_SHARE:.0f} %): with few sets of a kind the folds train on fewer still "
        "and judge harshly, but check the file on runs of another set "
        "(odokit validate)"
        for k in cv.overconfident()
    )


def check_stand_in(reason: str) -> None:
    """Refuse a conservative model for what it cannot stand in for (``Identifiability.fatal``)."""
    if reason:
        why = (
            "Expected runs in `runs_by_set` that a conservative model can stand in for: "
            f"{reason} (upper interval ends widen what the runs measured, not what they "
            "never showed)"
        )
        raise UndeterminedError(why, fatal=True)

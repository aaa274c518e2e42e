"""What a robot calibration must show before it is written (the refusals of
:func:`odokit.calibration.robot.calibrate_robot`, each an
:class:`~odokit.errors.UndeterminedError`):

* runs from at least :data:`MIN_SETS` recording sets that each determine the geometry
  (:func:`too_few_sets`, a :class:`~odokit.errors.TooFewSetsError`), unless the caller
  accepts a covariance that holds under the calibration's conditions only;
* every kind of motion in more than one recording set (:func:`check_folds`, before any
  fit): the set left out in a fold of the cross-validation must leave the others holding
  it, or that fold trains without it and how it moves between sets is unknown;
* a leave-one-set-out validation honest on every kind of run (:func:`check_honest`:
  no kind whose share inside the 95 % region is below
  :data:`~odokit.calibration.cross_validation.HONEST_SHARE` beyond doubt);
* for a conservative file (upper interval ends), runs it can stand in for
  (:func:`check_stand_in`: not a kind of motion the runs lack, not a term with no bound).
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
    "check_folds",
    "check_honest",
    "check_stand_in",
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


def check_folds(
    names: Sequence[str], sets: Sequence[Sequence[RunWithTruth]], robot: DiffDrive
) -> None:
    """Refuse sets one of which holds the only runs of a kind of motion (module docstring)."""
    contents = [[motion_content(r, robot) for r in s] for s in sets]
    for i, name in enumerate(names):
        lack = covered_by([c for j, cs in enumerate(contents) if j != i for c in cs]).lack()
        if lack:
            raise UndeterminedError(
                "Expected each kind of motion in the runs of more than one recording set (the "
                f"set a fold of the cross-validation leaves out), got: without {name!r}, "
                f"{lack}; record each kind of motion in at least 2 recording sets",
                fatal=True,
            )


def check_honest(cv: CrossValidation, conservative: bool) -> None:
    """Refuse a calibration its own cross-validation shows overconfident on a kind of run."""
    bad = cv.overconfident()
    if bad:
        k = bad[0]
        raise UndeterminedError(
            "Expected a calibration honest on the recording sets it leaves out, got "
            f"{k.kind}: {round(k.inside * k.runs)} of {k.runs} inside the 95 % region (the "
            f"upper end of its 95 % interval {100 * k.inside_upper:.0f} %, below "
            f"{100 * HONEST_SHARE:.0f} %): the "
            "sets differ by more than the model carries; record every kind of motion in "
            "every recording set",
            fatal=conservative,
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

"""Leave-one-set-out cross-validation of a robot calibration: each recording set left out
in turn, the model fitted on the others, the left-out runs' end errors scored against the
predicted 95 % region (:func:`~odokit.calibration.error_fit.end_prediction`: robot terms,
GT noise, start clock, lever arm and its uncertainty, the fold's ``S Sigma_p S^T`` from the
fit's ``calibration_cov``). Per kind of run: the share inside, its binomial standard error
and the mean NEES (3 when honest). Step 6 of :mod:`odokit.calibration.robot`, which gives
the fit of a fold, and notes a kind :meth:`CrossValidation.overconfident`: its share inside
below :data:`HONEST_SHARE` beyond doubt (the upper end of the Clopper-Pearson 95 % interval
of the share under it: 8 of 16 turns, up to 75 %, are; 6 of 8 lines, up to 97 %, are not;
:mod:`odokit.calibration.gates`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import beta

from odokit.calibration.error_fit import ErrorModelFit, end_error, end_prediction
from odokit.calibration.runs import RunWithTruth
from odokit.core.robot import DiffDrive
from odokit.core.stats import CHI2_3DOF_95

__all__ = ["HONEST_SHARE", "CrossValidation", "KindCV", "leave_one_set_out"]

HONEST_SHARE = 0.85  # a kind's share inside the 95 % region that counts as honest (issue 20)

KIND_ORDER = ("square", "circular", "line", "turn", "arc", "mixed")
# a fold: the indices of the sets to fit on -> the fitted model and its geometry
FoldFit = Callable[[Sequence[int]], tuple[ErrorModelFit, DiffDrive]]


@dataclass(frozen=True)
class KindCV:
    """Cross-validated scores of one kind of run: the share of end poses inside the 95 %
    region, its binomial standard error, the mean NEES (3 when honest)."""

    kind: str
    runs: int
    inside: float
    inside_se: float
    nees_mean: float

    @property
    def inside_runs(self) -> int:
        """How many runs' end poses fell inside the 95 % region."""
        return round(self.inside * self.runs)

    @property
    def inside_upper(self) -> float:
        """The Clopper-Pearson 95 % upper bound of the share inside."""
        k = self.inside_runs
        return 1.0 if k >= self.runs else float(beta.ppf(0.975, k + 1, self.runs - k))

    def as_dict(self) -> dict[str, object]:
        return {
            "runs": self.runs,
            "inside": self.inside,
            "inside_se": self.inside_se,
            "nees_mean": self.nees_mean,
        }


@dataclass(frozen=True)
class CrossValidation:
    """Leave-one-set-out scores: per kind and pooled (``all``), and each fold's model."""

    kinds: tuple[KindCV, ...]
    pooled: KindCV
    folds: tuple[tuple[str, tuple[str, ...]], ...]  # (set left out, the terms selected)
    nees: tuple[tuple[str, str, float], ...]  # (set, kind, NEES) per run
    notes: tuple[str, ...] = ()  # what the scores cannot say (odokit.calibration.gates)

    def overconfident(self) -> tuple[KindCV, ...]:
        """The kinds whose share inside is below :data:`HONEST_SHARE` beyond doubt (their
        :attr:`KindCV.inside_upper` under it)."""
        return tuple(k for k in self.kinds if k.inside_upper < HONEST_SHARE)

    def as_dict(self) -> dict[str, object]:
        return {
            "method": "leave one set out",
            "folds": len(self.folds),
            **{k.kind: k.as_dict() for k in self.kinds},
            "all": self.pooled.as_dict(),
            "notes": list(self.notes),
        }


def leave_one_set_out(
    names: Sequence[str],
    sets: Sequence[Sequence[RunWithTruth]],
    kinds: Sequence[Sequence[str]],
    fold: FoldFit,
    progress: Callable[[str], None],
) -> CrossValidation:
    """Each set left out in turn: ``fold`` fits the others, the set's runs are scored
    (``kinds``: each run's kind, for the table)."""
    folds = []
    nees: list[tuple[str, str, float]] = []
    for i, name in enumerate(names):
        progress(f"fold {i + 1} of {len(names)}: {name} left out")
        fit, robot = fold([j for j in range(len(sets)) if j != i])
        folds.append((name, fit.terms))
        for run, kind in zip(sets[i], kinds[i], strict=True):
            mean, cov = end_prediction(fit, run, robot)
            d = end_error(run, robot) - mean
            nees.append((name, kind, float(d @ np.linalg.solve(cov, d))))
    order = [k for k in KIND_ORDER if any(x[1] == k for x in nees)]
    order += sorted({x[1] for x in nees} - set(order))
    per_kind = tuple(_score(k, [x[2] for x in nees if x[1] == k]) for k in order)
    return CrossValidation(per_kind, _score("all", [x[2] for x in nees]), tuple(folds), tuple(nees))


def _score(kind: str, values: Sequence[float]) -> KindCV:
    v = np.asarray(values, dtype=float)
    share = float(np.mean(v <= CHI2_3DOF_95))
    se = math.sqrt(max(share * (1.0 - share), 0.25 / v.size) / v.size)  # floored at p = 1/2n
    return KindCV(kind, int(v.size), share, se, float(v.mean()))

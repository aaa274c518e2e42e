"""Forward selection of the error model's terms (the protocol of
``docs/research/held_out_day/PROTOCOL.md``, stated in :mod:`odokit.calibration.error_fit`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from odokit.calibration.error_fit._blocks import FIXED_EFFECTS, VARIANCE_TERMS
from odokit.calibration.error_fit._likelihood import Data, Fit, Model
from odokit.calibration.error_fit._optimize import fit
from odokit.calibration.error_fit._profile import lr_p_value

__all__ = [
    "ALWAYS",
    "NUISANCE_CANDIDATES",
    "ROBOT_CANDIDATES",
    "TERMS",
    "SelectionStep",
    "Selector",
    "json_number",
    "model_of",
]

TERMS = (
    "k_left",
    "k_right",
    "along",
    "turn_along",
    "turn_heading",
    "gt_pos",
    "gt_head",
    "tau",
    "mu_tau",
    "lever",
)
ALWAYS = ("k_left", "k_right", "gt_pos", "gt_head")  # in every model when selecting
NUISANCE_CANDIDATES = ("tau", "mu_tau", "lever")
ROBOT_CANDIDATES = ("turn_along", "turn_heading", "along")  # the protocol's D, T, E


def json_number(x: float) -> float | None:
    """``x``, or None when it is not finite (JSON has no inf or nan)."""
    return x if math.isfinite(x) else None


@dataclass(frozen=True)
class SelectionStep:
    """One model tried in the forward selection.

    ``terms`` the model's terms; ``added`` the candidate tried (None for the base model);
    ``deviance`` -2 log L; ``n_params``; ``aic``, ``bic`` (``n`` = the number of error
    components); ``lr``, ``p`` of the candidate against the model it was added to;
    ``accepted`` whether it was taken in.
    """

    terms: tuple[str, ...]
    added: str | None
    deviance: float
    n_params: int
    aic: float
    bic: float
    lr: float
    p: float
    accepted: bool

    def as_dict(self) -> dict[str, object]:
        return {
            "terms": list(self.terms),
            "added": self.added,
            "deviance": json_number(self.deviance),
            "n_params": self.n_params,
            "aic": json_number(self.aic),
            "bic": json_number(self.bic),
            "lr": json_number(self.lr),
            "p": json_number(self.p),
            "accepted": self.accepted,
        }


def model_of(terms: Sequence[str]) -> Model:
    """The likelihood's model of a set of terms (``lever`` is ``lever_x``, ``lever_y``)."""
    free = tuple(t for t in VARIANCE_TERMS if t in terms)
    lever = "lever" in terms
    fixed = tuple(f for f in FIXED_EFFECTS if f in terms or (lever and f.startswith("lever")))
    return Model(free, fixed)


class Selector:
    """Forward selection (module docstring) with a cache of the fitted models."""

    def __init__(self, data: Data, alpha: float) -> None:
        self.data, self.alpha = data, alpha
        self.fits: dict[frozenset[str], Fit] = {}
        self.rows: list[SelectionStep] = []

    def get(self, terms: Sequence[str]) -> Fit:
        """The fit of a set of terms, started from the estimates of the models fitted."""
        key = frozenset(terms)
        if key not in self.fits:
            start: dict[str, float] = {}
            for f in self.fits.values():
                start.update({k: v for k, v in f.var.items() if v > 0 or k not in start})
            self.fits[key] = fit(self.data, model_of(terms), start or None)
        return self.fits[key]

    def row(self, terms: Sequence[str], added: str | None, lr: float, p: float, ok: bool) -> None:
        f = self.get(terms)
        k, n = f.model.n_params, self.data.n
        self.rows.append(
            SelectionStep(
                tuple(t for t in TERMS if t in terms),
                added,
                f.deviance,
                k,
                f.deviance + 2 * k,
                f.deviance + k * math.log(n),
                lr,
                p,
                ok,
            )
        )

    def stage(self, current: list[str], candidates: Sequence[str]) -> list[str]:
        """Forward selection among ``candidates`` on top of ``current`` (derivation 9)."""
        remaining = list(candidates)
        while remaining:
            cur = self.get(current).deviance
            trials = []
            for t in remaining:
                lr = cur - self.get([*current, t]).deviance
                nv = 1 if t in VARIANCE_TERMS else 0
                nf = 0 if nv else (2 if t == "lever" else 1)
                trials.append((lr_p_value(lr, nv, nf) if math.isfinite(lr) else 1.0, t, lr))
            p, t, _ = min(trials, key=lambda z: z[0])  # ties: the candidates' order
            take = p < self.alpha
            for pj, tj, lrj in trials:
                self.row([*current, tj], tj, lrj, pj, take and tj == t)
            if not take:
                break
            current = [*current, t]
            remaining.remove(t)
        return current

    def run(self, terms: Sequence[str]) -> list[str]:
        """The protocol: the terms always in, then the nuisance, then the robot stage."""
        current = [t for t in ALWAYS if t in terms]
        self.row(current, None, math.nan, math.nan, True)
        current = self.stage(current, [t for t in NUISANCE_CANDIDATES if t in terms])
        return self.stage(current, [t for t in ROBOT_CANDIDATES if t in terms])

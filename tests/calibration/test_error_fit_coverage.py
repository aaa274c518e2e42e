"""Synthetic coverage of the error-model fit's profile intervals (the issue's requirement).

Every synthetic data set repeats four paths (a 1.5 m line, a 2 pi spot turn, a circle of
radius 0.5 m, a 1 m square with spot turns), each ending at rest, drawn per sample from the
full model with known parameters (``COVERAGE_TRUTH``): wheel noise on both wheels (eq. 4),
a heading slip per radian turned (``SlipNoise.turn_heading``), GT noise at every sample, the
GT relative to its own first sample. The fit is the fixed model (no selection). Per
parameter: the share of data sets whose 95 % profile interval covers the truth, and the
mean estimate against the truth in standard errors of the mean (the estimates' sd / sqrt n).

End heading standard deviations are 0.06 (line), 0.07 (spot turn), 0.10 (circle) and
0.12 rad (square). Where the first-order model stops holding: with 1.43 times that noise
(``TRUTH``, 0.09-0.17 rad) the wheel constants' intervals cover only 84-93 %, the less the
more runs a set has (the second-order shortening of the path, ~ L sigma_theta^2 / 6, is
then comparable to the along-track noise); ``benchmarks/study_error_fit_coverage.py``
prints both tables with more sets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from test_error_fit import ROBOT, TRUTH, synthetic_runs

from odokit.calibration.error_fit import fit_error_model

TERMS = ("k_left", "k_right", "turn_heading", "gt_pos", "gt_head")
SCALED = ("k_left", "k_right", "turn_heading")
COVERAGE_TRUTH = {k: (0.7 * v if k in SCALED else v) for k, v in TRUTH.items()}


@dataclass(frozen=True)
class Coverage:
    """One parameter's row of the study."""

    name: str
    truth: float
    estimates: np.ndarray
    covered: np.ndarray

    @property
    def n(self) -> int:
        return int(self.estimates.size)

    @property
    def coverage(self) -> float:
        return float(self.covered.mean())

    def z_mean(self, power: int = 1) -> float:
        """(mean of estimate**power - truth**power) in standard errors of the mean."""
        e = self.estimates**power
        return float((e.mean() - self.truth**power) / (e.std(ddof=1) / math.sqrt(self.n)))


def coverage_study(
    n_sets: int,
    reps: int,
    seed: int,
    truth: dict[str, float] = COVERAGE_TRUTH,
    size: float = 1.0,
    every: float | None = None,
) -> list[Coverage]:
    """Fit ``n_sets`` synthetic data sets of ``reps`` runs per path (module docstring); with
    ``every``, over windows of that many seconds (``fit_error_model(every=...)``)."""
    est = {k: [] for k in TERMS}  # type: dict[str, list[float]]
    hit = {k: [] for k in TERMS}  # type: dict[str, list[bool]]
    for s in range(n_sets):
        runs = synthetic_runs(truth, reps, seed=seed + s, size=size)
        fit = fit_error_model(runs, ROBOT, terms=TERMS, select=False, every=every)
        for k in TERMS:
            lo, hi = fit.intervals[k]
            est[k].append(fit.parameters[k])
            hit[k].append(lo <= truth[k] <= hi)
    return [Coverage(k, truth[k], np.array(est[k]), np.array(hit[k])) for k in TERMS]


def table(rows: list[Coverage]) -> str:
    """The study's table, one line per parameter."""
    out = [
        f"{'parameter':<14}{'truth':>10}{'mean est':>11}{'sd est':>10}{'z(sd)':>7}"
        f"{'z(var)':>8}{'coverage':>10}{'+- se':>7}"
    ]
    for r in rows:
        se = math.sqrt(r.coverage * (1 - r.coverage) / r.n)
        out.append(
            f"{r.name:<14}{r.truth:10.3e}{r.estimates.mean():11.3e}{r.estimates.std(ddof=1):10.2e}"
            f"{r.z_mean():7.2f}{r.z_mean(2):8.2f}{100 * r.coverage:9.0f}%{100 * se:6.1f}"
        )
    return "\n".join(out)


# 100 sets: the binomial standard error of a 95 % coverage is sqrt(0.95 * 0.05 / 100) =
# 2.2 %, so 95 % +- 3 se is [88.5 %, 100 %]; intersected with the 90-99 %: at most
# 1 and at least 10 of the 100 intervals miss. Under exact 95 % coverage each parameter
# fails that by chance with probability 1.2 % (0.6 % each side, binomial).
N_SETS, REPS = 100, 6
COVERAGE_RANGE = (max(0.95 - 3 * math.sqrt(0.95 * 0.05 / N_SETS), 0.90), 0.99)


@pytest.mark.slow
def test_profile_intervals_cover_and_estimates_are_unbiased() -> None:
    rows = coverage_study(N_SETS, REPS, seed=20261214)  # 24 runs per set
    print("\n" + table(rows))
    for r in rows:
        assert COVERAGE_RANGE[0] <= r.coverage <= COVERAGE_RANGE[1], (r.name, r.coverage)
        # the mean of the variance estimates (ML is nearly unbiased for the variances here,
        # with no fixed effects), within 3 standard errors of the mean of the truth
        assert abs(r.z_mean(2)) < 3.0, (r.name, r.z_mean(2))

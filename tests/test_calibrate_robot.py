"""``odokit calibrate robot`` and the identifiability decision behind it (issue 20): the
flow on bundled and synthetic runs, its refusals, ``--check``, and the noise fit on a
noise-free simulated ground truth."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from odokit.calibration.error_fit import fit_error_model
from test_error_fit import ROBOT, TRUTH, synthetic_runs


def _no_standstill(runs: list) -> list:
    """The runs without their final standstill (12 samples): no GT scatter at rest."""
    return [
        replace(
            r,
            t=r.t[:-12],
            gt=r.gt[:-12],
            ticks_left=r.ticks_left[:-12],
            ticks_right=r.ticks_right[:-12],
        )
        for r in runs
    ]


def test_noise_fit_on_a_noise_free_ground_truth_gives_a_result() -> None:
    """A simulation's ground truth has no noise: with no standstill the GT variances have
    no scatter to be held up by and run to 0, where the scatter's share of the information
    was ``0 / max(v, 1e-300) ** 2``, a ZeroDivisionError (1e-300 squared underflows)."""
    truth = {**TRUTH, "gt_pos": 0.0, "gt_head": 0.0}
    for runs in (synthetic_runs(truth, 6, seed=3), _no_standstill(synthetic_runs(truth, 6, 3))):
        fit = fit_error_model(runs, ROBOT)
        for k in ("k_left", "k_right"):
            lo, hi = fit.intervals[k]
            assert lo <= fit.parameters[k] <= hi and np.isfinite(hi)
    # and with no noise at all, odometry equal to the GT: a result, zeros
    quiet = _no_standstill(synthetic_runs(dict.fromkeys(TRUTH, 0.0), 3, seed=3))
    fit = fit_error_model(quiet, ROBOT)
    assert fit.parameters["k_left"] == fit.parameters["k_right"] == 0.0

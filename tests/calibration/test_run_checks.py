"""What calibration refuses before it fits (issue 21 items 9, 10 and 12): a failed encoder,
ground truth that is no pose in metres, windows shorter than the sampling or more work than
the fit allows. Each is one OdokitInputError naming the run or argument."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from odokit.calibration.error_fit import fit_error_model
from odokit.calibration.trajectory import calibrate_trajectory
from odokit.errors import OdokitInputError
from odokit.io.optiodom import OptiOdomRun, bundled_set_dirs, read_set

SQUARES = read_set(bundled_set_dirs("square")[0])
RUNS = list(SQUARES.runs)
ROBOT = SQUARES.robot()


@dataclass(frozen=True)
class Run:
    t: np.ndarray
    gt: np.ndarray
    ticks_left: np.ndarray
    ticks_right: np.ndarray


def _changed(run: OptiOdomRun, *, ticks: float = 1.0, gt_scale: float = 1.0) -> Run:
    return Run(run.t, run.gt * gt_scale, run.ticks_left * ticks, run.ticks_right * ticks)


def test_a_failed_encoder_run_is_refused_not_calibrated_as_nominal() -> None:
    runs = [*RUNS[1:], _changed(RUNS[0], ticks=0.0)]
    with pytest.raises(OdokitInputError, match=r"`runs\[\d+\]` to have encoder ticks.*failed"):
        calibrate_trajectory(runs, ROBOT)


def test_a_run_standing_still_with_zero_ticks_is_not_a_failed_encoder() -> None:
    still = Run(RUNS[0].t, np.repeat(RUNS[0].gt[:1], RUNS[0].t.size, axis=0),
                0 * RUNS[0].ticks_left, 0 * RUNS[0].ticks_right)  # fmt: skip
    calibrate_trajectory([*RUNS, still], ROBOT)  # no error: it moved neither way


@pytest.mark.parametrize("scale", [1e160, 1e300])
def test_ground_truth_far_beyond_any_site_is_refused(scale: float) -> None:
    with pytest.raises(OdokitInputError, match=r"`runs\[0\]\.gt` positions within 1e\+08 m"):
        calibrate_trajectory([_changed(RUNS[0], gt_scale=scale)], ROBOT)


def test_runs_that_determine_nothing_are_refused() -> None:
    still = Run(RUNS[0].t, np.repeat(RUNS[0].gt[:1], RUNS[0].t.size, axis=0),
                0 * RUNS[0].ticks_left, 0 * RUNS[0].ticks_right)  # fmt: skip
    with pytest.raises(OdokitInputError, match="to determine the geometry"):
        calibrate_trajectory([still], ROBOT)


@pytest.mark.parametrize("every", [1e-300, 1e-9, 0.2])
def test_windows_shorter_than_five_samples_are_refused(every: float) -> None:
    with pytest.raises(OdokitInputError, match=r"`every` >= 0\.25 s \(5 samples of 0\.05 s\)"):
        fit_error_model(RUNS[:1], ROBOT, every=every, select=False)


def test_windows_whose_covariance_blocks_exceed_the_budget_are_refused() -> None:
    long = [_changed(r) for r in RUNS] * 12  # 72 runs of 69 s
    least = r"`every` >= 0\.558 s for these 72 runs \(4993 s of motion\)"
    with pytest.raises(OdokitInputError, match=least):
        fit_error_model(long, ROBOT, every=0.3, select=False)

"""Issue 20, a diagnosis (changes no model): why the December calibration is conservative on
June. The between-set term of ``calibrate robot`` is the spread of the geometry between
the 15 December recording sets; this script measures the same spread between the 14 June
sets, each day's sets calibrated alone exactly as ``calibrate robot`` calibrates
December's (clocks aligned with the nominal robot, :func:`calibrate_trajectory` per set
from the nominal robot, :func:`fit_between_sets` relative to the day's pooled geometry),
and prints December's leave-one-set-out scores per left-out set: what one recording set's
share inside and mean NEES look like under the model.

    PYTHONPATH=src OPENBLAS_NUM_THREADS=1 python research/between_sets/two_days.py

It scores nothing on June: June's sets are calibrated on their own (their ground truth is
the data of this diagnosis), and no figure of it feeds a model or a threshold.
"""

from __future__ import annotations

import sys
from collections import defaultdict
from collections.abc import Mapping, Sequence

import numpy as np

from odokit.calibration.between_sets import BetweenSets, fit_between_sets
from odokit.calibration.clock import align_run, estimate_clock
from odokit.calibration.robot import calibrate_robot
from odokit.calibration.runs import RunWithTruth
from odokit.calibration.trajectory import calibrate_trajectory
from odokit.core.robot import DiffDrive
from odokit.core.stats import CHI2_3DOF_95
from odokit.io.optiodom import bundled_set_dirs, read_set

DAYS = ("2020-12", "2020-06")


def aligned(day: str) -> tuple[Mapping[str, Sequence[RunWithTruth]], dict[str, str], DiffDrive]:
    """The day's runs by set, their clocks aligned with the nominal robot (as ``calibrate
    robot`` aligns them), each set's kind, and the nominal robot."""
    sets = [read_set(d) for d in bundled_set_dirs(day=day)]
    nominal = sets[0].robot()
    runs = {s.set_id: [align_run(r, estimate_clock(r, nominal)) for r in s.runs] for s in sets}
    return runs, {s.set_id: s.kind for s in sets}, nominal


def between(runs: Mapping[str, Sequence[RunWithTruth]], nominal: DiffDrive) -> BetweenSets:
    """The between-set spread of aligned runs, as ``calibrate robot`` would estimate it."""
    pooled = calibrate_trajectory([r for rs in runs.values() for r in rs], nominal).robot
    own = {k: calibrate_trajectory(v, nominal) for k, v in runs.items()}
    return fit_between_sets(runs, pooled, calibrations=own)


def main() -> None:
    print("between-set spread of the geometry, each day's sets calibrated alone")
    print(f"{'day':8} {'sets':>4}  {'left_scale sd (95 %)':>26}  {'right_scale sd':>26}  "
          f"{'wheel_base sd, mm':>24}")  # fmt: skip
    days = {day: aligned(day) for day in DAYS}
    for day, (runs, _, nominal) in days.items():
        b = between(runs, nominal)
        cells = []
        for j, (k, unit) in enumerate(
            (("left_scale", 1e6), ("right_scale", 1e6), ("wheel_base", 1e3))
        ):
            _, lo, hi = b.intervals[k]["sd"]  # Q-profile interval (derivation 4)
            sd = float(np.sqrt(b.between[j, j]))  # the moment estimate calibrate robot prints
            f = ".0f" if unit == 1e6 else ".2f"
            cells.append(f"{sd * unit:{f}} ({lo * unit:{f}}-{hi * unit:{f}})")
        print(f"{day:8} {len(b.sets):4d}  {cells[0]:>26}  {cells[1]:>26}  {cells[2]:>24}")
        sys.stdout.flush()
    runs, set_kind, nominal = days[DAYS[0]]
    cal = calibrate_robot(runs, nominal, align_clocks=False)  # aligned above
    assert cal.cross_validation is not None
    by_set: dict[str, list[tuple[str, float]]] = defaultdict(list)
    for name, kind, value in cal.cross_validation.nees:
        by_set[name].append((kind, value))
    print("\nDecember leave-one-set-out, per left-out set (share inside the 95 % region, "
          "mean NEES)")  # fmt: skip
    for name, rows in by_set.items():
        v = np.array([x for _, x in rows])
        kinds = ", ".join(sorted({k for k, _ in rows}))
        share = 100 * np.mean(v <= CHI2_3DOF_95)
        print(f"{name}  {set_kind[name]:9} {v.size:2d} runs ({kinds}): ", end="")
        print(f"{share:5.1f} % inside, mean NEES {v.mean():5.2f}")


if __name__ == "__main__":
    main()

"""Windowed (2 s) or whole-run trajectory calibration? Chosen on the calibration day only.

Leave-one-set-out cross-validation on the 15 December sets (clock-aligned runs): calibrate
on 14 sets with ``window=40`` and with ``window=None`` (whole runs), score the RMS end position
error of the left-out set's runs, pooled per kind. The window with the smaller cross-validated
RMS is the pick; the June RMS of both is printed after it, for information only.

    .venv/bin/python research/held_out_day/window_cv.py   # ~5 min -> window_cv.txt
"""

from __future__ import annotations

import numpy as np

from odokit.calibration.clock import align_run, estimate_clock
from odokit.calibration.trajectory import calibrate_trajectory
from odokit.calibration.umbmark import endpoint_errors
from odokit.io.optiodom import bundled_set_dirs, read_set
from odokit.studies.held_out import CALIBRATION_DAY, HELD_OUT_DAY, load_day

WINDOWS = {"2 s windows": 40, "whole runs": None}
KINDS = ("square", "circular", "line", "turn")


def rms(errors: list[np.ndarray]) -> float:
    e = np.concatenate(errors) if errors else np.zeros((0, 3))
    return float(np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1)))) if e.size else float("nan")


def main() -> None:
    cal = load_day(CALIBRATION_DAY)
    nominal = read_set(bundled_set_dirs("square")[0]).robot()
    runs = [align_run(r, estimate_clock(r, nominal)) for r in cal.runs]
    groups = sorted(set(cal.groups))
    cv: dict[str, dict[str, list[np.ndarray]]] = {w: {k: [] for k in KINDS} for w in WINDOWS}
    for g in groups:
        train = [r for r, gg in zip(runs, cal.groups, strict=True) if gg != g]
        test = [(r, k) for r, k, gg in zip(runs, cal.kinds, cal.groups, strict=True) if gg == g]
        for name, w in WINDOWS.items():
            robot = calibrate_trajectory(train, nominal, window=w).robot
            for r, k in test:
                cv[name][k].append(endpoint_errors([r], robot))
    print("leave-one-set-out RMS end position error on the December sets (mm):")
    for name in WINDOWS:
        per = {k: rms(v) * 1e3 for k, v in cv[name].items()}
        pooled = rms([e for v in cv[name].values() for e in v]) * 1e3
        print(
            f"  {name:<12}"
            + "  ".join(f"{k} {v:6.1f}" for k, v in per.items())
            + f"  all {pooled:6.1f}"
        )
    pick = min(WINDOWS, key=lambda n: rms([e for v in cv[n].values() for e in v]))
    print("pick (smaller pooled cross-validated RMS):", pick)
    held = load_day(HELD_OUT_DAY)
    print("June RMS end position error (mm), calibrated on all December runs:")
    for name, w in WINDOWS.items():
        robot = calibrate_trajectory(runs, nominal, window=w).robot
        e = endpoint_errors(list(held.runs), robot)
        per = {k: rms([e[np.array(held.kinds) == k]]) * 1e3 for k in KINDS}
        print(
            f"  {name:<12}"
            + "  ".join(f"{k} {v:6.1f}" for k, v in per.items())
            + f"  all {rms([e]) * 1e3:6.1f}"
        )


if __name__ == "__main__":
    main()

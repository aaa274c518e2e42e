"""End points or whole-motion windows on the real robot: leave-one-set-out on December.

The protocol is PROTOCOL.md (committed before this script first ran). June is not read.

    .venv/bin/python research/trajectory_windows/cv.py     # -> cv.txt
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np

from odokit.calibration.clock import align_run, estimate_clock
from odokit.calibration.error_fit import ErrorModelFit, end_error, end_prediction
from odokit.calibration.error_fit._blocks import build_block
from odokit.calibration.error_fit._fit import _result
from odokit.calibration.error_fit._likelihood import stack
from odokit.calibration.error_fit._select import TERMS, Selector
from odokit.calibration.error_fit._windows import windowed
from odokit.calibration.runs import RunWithTruth
from odokit.calibration.trajectory import calibrate_trajectory
from odokit.core.robot import DiffDrive
from odokit.core.stats import CHI2_3DOF_95
from odokit.io.optiodom import bundled_set_dirs, read_set
from odokit.studies.held_out import CALIBRATION_DAY, load_day

CANDIDATES = {"end points": None, "windows 2 s": 2.0}
KINDS = ("square", "circular", "line", "turn")


def selected_fit(
    runs: Sequence[RunWithTruth], robot: DiffDrive, every: float | None
) -> ErrorModelFit:
    """The forward selection's model (no intervals: they do not enter the prediction)."""
    blocks = [build_block(r, robot, every=every) for r in runs]
    if every is not None:
        blocks = [windowed(b) for b in blocks]
    data = stack(blocks, None)
    sel = Selector(data, 0.05)
    best = sel.get(sel.run(TERMS))
    return _result(best, {}, tuple(sel.rows), data.n, None, ())


def main() -> None:
    cal = load_day(CALIBRATION_DAY)
    nominal = read_set(bundled_set_dirs("square", CALIBRATION_DAY)[0]).robot()
    runs = [align_run(r, estimate_clock(r, nominal)) for r in cal.runs]
    groups = sorted(set(cal.groups))
    nees = {c: [] for c in CANDIDATES}  # type: dict[str, list[tuple[str, float]]]
    for g in groups:
        t0 = time.perf_counter()
        train = [r for r, gg in zip(runs, cal.groups, strict=True) if gg != g]
        test = [(r, k) for r, k, gg in zip(runs, cal.kinds, cal.groups, strict=True) if gg == g]
        robot = calibrate_trajectory(train, nominal).robot
        line = [f"fold {g}:"]
        for name, every in CANDIDATES.items():
            fit = selected_fit(train, robot, every)
            for r, k in test:
                mean, cov = end_prediction(fit, r, robot)
                d = end_error(r, robot) - mean
                nees[name].append((k, float(d @ np.linalg.solve(cov, d))))
            line.append(f"{name}: {', '.join(t for t in fit.terms)}")
        print(" | ".join(line), f"({time.perf_counter() - t0:.0f} s)", flush=True)
    print("\nleave-one-set-out on the December sets: share inside the 95 % region / mean NEES")
    for name in CANDIDATES:
        cells = []
        for k in (*KINDS, "all"):
            v = np.array([x for kk, x in nees[name] if k in ("all", kk)])
            inside = float(np.mean(v <= CHI2_3DOF_95))
            se = math.sqrt(inside * (1 - inside) / v.size)
            cells.append(
                f"{k} {100 * inside:5.1f}+-{100 * se:3.1f} % / {v.mean():5.2f} (n {v.size})"
            )
        print(f"  {name:<12}", " | ".join(cells))
    a = np.array([x <= CHI2_3DOF_95 for _, x in nees["end points"]])
    b = np.array([x <= CHI2_3DOF_95 for _, x in nees["windows 2 s"]])
    n, disc = a.size, int(np.sum(a != b))
    da, db = abs(a.mean() - 0.95), abs(b.mean() - 0.95)
    se = math.sqrt(disc) / n
    print(
        f"\npooled |share - 95 %|: end points {100 * da:.1f} %, windows {100 * db:.1f} %; "
        f"paired se of the difference {100 * se:.1f} % ({disc} discordant runs of {n})"
    )
    pick = "windows 2 s" if da - db > 2 * se else "end points"
    print("decision (PROTOCOL.md):", pick)


if __name__ == "__main__":
    main()

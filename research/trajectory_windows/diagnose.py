"""What the windows of the real robot show: observed against predicted window errors.

The windowed fit (every=2 s, forward selection) on all 62 December runs; then, per kind of
run and bin of the turn rate at the window's end, the mean squared window error over its
predicted variance (fitted model, GT noise included), heading and position. A ratio near 1
is a model that describes the windows; growth with the turn rate points at the clock. Also
the rms of the window headings and the correlation of adjacent windows' headings (a
non-accumulating error makes it negative).

    .venv/bin/python research/trajectory_windows/diagnose.py   # -> diagnose.txt
"""

from __future__ import annotations

import numpy as np

from odokit.calibration.clock import align_run, estimate_clock
from odokit.calibration.error_fit import fit_error_model
from odokit.calibration.error_fit._blocks import (
    FIXED_EFFECTS,
    VARIANCE_TERMS,
    build_block,
    odometry_velocity,
)
from odokit.calibration.error_fit._windows import windowed
from odokit.calibration.runs import wheel_distances
from odokit.calibration.trajectory import calibrate_trajectory
from odokit.core.kinematics import integrate
from odokit.io.optiodom import bundled_set_dirs, read_set
from odokit.studies.held_out import CALIBRATION_DAY, load_day

BINS = ((0.0, 0.05), (0.05, 0.3), (0.3, 0.8), (0.8, 5.0))  # |turn rate|, rad/s


def main() -> None:
    cal = load_day(CALIBRATION_DAY)
    nominal = read_set(bundled_set_dirs("square", CALIBRATION_DAY)[0]).robot()
    runs = [align_run(r, estimate_clock(r, nominal)) for r in cal.runs]
    robot = calibrate_trajectory(runs, nominal).robot
    fits = {
        "end points": fit_error_model(runs, robot, kinds=cal.kinds, groups=cal.groups),
        "windows 2 s": fit_error_model(runs, robot, kinds=cal.kinds, groups=cal.groups, every=2.0),
    }
    for name, fit in fits.items():
        print(f"{name} fit: terms {', '.join(fit.terms)}")
        for k, v in fit.parameters.items():
            lo, hi = fit.intervals[k]
            print(f"  {k:<13}{v: .3e}  [{lo: .3e}, {hi: .3e}]")
    p = fits["windows 2 s"].parameters
    rows, pairs, heads = [], [], []
    for r, kind in zip(runs, cal.kinds, strict=True):
        b = windowed(build_block(r, robot, every=2.0))
        h = b.y.reshape(-1, 3)[:, 2]
        heads.append(h)
        pairs.append(np.stack([h[:-1], h[1:]], axis=-1))
        mean = b.x @ np.array([p.get(f, 0.0) for f in FIXED_EFFECTS])
        var = np.diag(sum(p[k] ** 2 * b.units[k] for k in VARIANCE_TERMS if p.get(k, 0.0)))
        dl, dr = wheel_distances(r, robot)
        w = odometry_velocity(np.asarray(r.t, float), integrate(dl, dr, robot.wheel_base), b.idx)
        res = (b.y - mean).reshape(-1, 3) ** 2
        for j in range(b.idx.size):
            rows.append((kind, abs(w[j, 2]), res[j], var.reshape(-1, 3)[j]))
    h, pr = np.concatenate(heads), np.concatenate(pairs)
    print(
        f"\nwindow heading errors (GT minus odometry): {h.size} windows, rms "
        f"{1e3 * np.sqrt(np.mean(h**2)):.1f} mrad, lag-1 correlation of adjacent windows "
        f"{np.corrcoef(pr[:, 0], pr[:, 1])[0, 1]:.2f}"
    )
    print("\nwindows under the windowed fit: mean squared error / mean predicted variance")
    print(f"  {'kind':<9}{'turn rate':>13}{'windows':>9}{'heading':>9}{'position':>10}")
    for kind in ("square", "circular", "line", "turn"):
        for lo, hi in BINS:
            sel = [x for x in rows if x[0] == kind and lo <= x[1] < hi]
            if len(sel) < 5:
                continue
            res = np.mean([x[2] for x in sel], axis=0)
            var = np.mean([x[3] for x in sel], axis=0)
            print(
                f"  {kind:<9}{lo:6.2f}-{hi:<6.2f}{len(sel):9d}{res[2] / var[2]:9.2f}"
                f"{(res[0] + res[1]) / (var[0] + var[1]):10.2f}"
            )


if __name__ == "__main__":
    main()

"""The paper's Fig. 4 on the real robot: end-point errors and the fitted model's ellipses.

Fits k_left, k_right by maximum likelihood to the repeated 1.7 m square runs (after
trajectory calibration) and draws, for the runs of one set in each sense, the end-point
errors with their sample 95 % ellipse and the fitted model's 95 % ellipse, in (x, y) and
in (x, theta) as the paper's Fig. 4 (a) and (b).

    python examples/noise_fit_fig4.py [OUT.png]
"""

from __future__ import annotations

import sys

import numpy as np

from odokit import dead_reckon
from odokit.calibration.umbmark import endpoint_errors
from odokit.io.optiodom import bundled_set_dirs, read_set
from odokit.plot import plot_endpoint_errors, pyplot
from odokit.studies.real_robot import run_study


def main(out: str = "fig4_noise.png") -> None:
    study = run_study()
    robot, k = study.trajectory.robot, study.noise
    print(f"k_left = {k.k_left:.2e} m^1/2, 95% CI [{k.k_left_ci[0]:.2e}, {k.k_left_ci[1]:.2e}]")
    print(f"k_right = {k.k_right:.2e} m^1/2, 95% CI [{k.k_right_ci[0]:.2e}, {k.k_right_ci[1]:.2e}]")
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 9))
    s = read_set(bundled_set_dirs("square")[0])  # one set: same path, one systematic offset
    for row, sense in zip(axes, ("cw", "ccw"), strict=True):
        sel = [r for r in s.runs if r.sense == sense]
        errors = endpoint_errors(sel, robot)
        covs = [
            dead_reckon(*r.wheel_distances(robot), robot.wheel_base, k.k_left, k.k_right).cov
            for r in sel
        ]
        model = np.mean(covs, axis=0) + np.diag([1e-3, 1e-3, 2e-3]) ** 2
        plot_endpoint_errors(row[0], errors, model)
        plot_endpoint_errors(
            row[1], errors, model, dims=(0, 2), labels=("e_x (mm)", "e_theta (mrad)")
        )
        for ax in row:
            ax.set_title(f"set {s.set_id}, {sense} squares, 1.7 m ({len(sel)} runs)")
    fig.tight_layout()
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:2])

"""Why some systematic errors cancel on closed paths and others reverse when driving backward.

Kelly (2002) asks: "Why do some errors seem to cancel out on closed paths while others
reverse when you drive backwards?" This example answers with odokit's transition-matrix
sensitivities, on a 2 m counter-clockwise square and on a 10 m out-and-back drive.

    python examples/systematic_errors.py
"""

from __future__ import annotations

import numpy as np

from odokit import dead_reckon
from odokit.core.kelly import Trajectory
from odokit.core.systematic import SystematicErrors, pose_error

B = 0.4  # wheel base, m


def square(side: float = 2.0, n: int = 50) -> Trajectory:
    quarter = np.pi / 2 * B / 2  # wheel travel of a 90 degree turn on the spot
    dl: list[float] = []
    dr: list[float] = []
    for _ in range(4):
        dl += [side / n] * n + [-quarter]
        dr += [side / n] * n + [quarter]
    return Trajectory.from_wheels(dl, dr, B)


def show(title: str, err: np.ndarray, at: dict[str, int]) -> None:
    print(title)
    for label, k in at.items():
        # millimetres and degrees; rounding first so that -1e-15 prints as +0.00
        dx, dy, dt = np.round(err[k] * [1e3, 1e3, 180 / np.pi], 4) + 0.0
        print(f"  {label:<10} dx {dx:+8.2f} mm  dy {dy:+8.2f} mm  dtheta {dt:+7.3f} deg")


def main() -> None:
    sq = square()
    marks = {"half-way": sq.n // 2, "closed": sq.n}
    e = 0.01
    show(
        f"Square, uniform scale of the robot by {e:.0%} (a units error): cancels when closed",
        pose_error(sq, SystematicErrors(e, e, e * B)),
        marks,
    )
    show(
        f"Square, both wheels {e:.0%} large, wheel base right: every turn {e:.0%} too big",
        pose_error(sq, SystematicErrors(e, e)),
        marks,
    )
    show(
        "Square, wheel base 4 mm larger than assumed: every turn too small",
        pose_error(sq, SystematicErrors(wheel_base=0.004)),
        marks,
    )

    n = 200
    step = np.concatenate((np.full(n, 0.05), np.full(n, -0.05)))
    line = Trajectory.from_wheels(step, step, B)
    err = pose_error(line, SystematicErrors(left_scale=0.002, right_scale=-0.002))
    show(
        "10 m forward then 10 m backward, wheels +-0.2 %: the error reverses and cancels",
        err,
        {"turnaround": n, "back home": 2 * n},
    )
    cov = dead_reckon(step, step, B, 0.001, 0.001).covs
    print(
        "  ...while the random error (k = 0.001 m^1/2) keeps growing: heading std "
        f"{np.degrees(np.sqrt(cov[n, 2, 2])):.3f} deg at the turnaround, "
        f"{np.degrees(np.sqrt(cov[-1, 2, 2])):.3f} deg back home"
    )
    print(
        "\nA scale error changes each distance by e * d: driving backward (d < 0) flips its "
        "sign, so out-and-back cancels; a random walk adds k^2 |d| either way."
    )


if __name__ == "__main__":
    main()

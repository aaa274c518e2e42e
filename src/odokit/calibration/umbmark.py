"""UMBmark calibration (Borenstein & Feng 1996; Chong & Kleeman 1997, eqs. 5-13).

The robot drives a square of side ``L`` clockwise and counter-clockwise, several times,
steered by its own odometry; the end-point errors ``e = (true end) - (odometry end)`` are
averaged per sense into centres of gravity (eqs. 5-6). Two systematic errors are assumed
to superpose: a wheel-base error (type A: every nominal 90 deg turn is off by ``alpha``)
and unequal wheel diameters (type B: every straight leg bends by ``beta``).

Conventions (odokit's, see :mod:`odokit.core.robot`): the square starts at the origin heading
along +x; ``alpha > 0`` when the true wheel base is larger than the nominal one (the robot
turns less than odometry believes, ``alpha = (pi/2) dB / B`` to first order); ``beta > 0``
when the right wheel is truly larger (the legs bend left, ``beta = 2 L e / B`` for wheel
scale errors ``+e`` right and ``-e`` left). The coefficients that map ``(alpha, beta)`` to
the four centre-of-gravity coordinates are not copied from the paper, whose signs depend
on its start corner and turning order: they are the first-order sensitivities of the
nominal squares computed by :mod:`odokit.core.systematic`, so eqs. 7-8 become a least-squares
solve of four equations in two unknowns (for the ideal square it reduces to the paper's
averages, ``|x|, |y| = 2 L alpha, 2 L beta`` combinations).

Then (Chong & Kleeman eqs. 9-12, with eq. 10 read as Borenstein and Feng's original,
``E_b = 90 deg / (90 deg - alpha)``, see ``NOTES.md`` of the seeds)::

    E_d = (L + B sin(beta / 2)) / (L - B sin(beta / 2))     # right / left diameter ratio
    E_b = (pi / 2) / (pi / 2 - alpha)
    c_l = 2 / (E_d + 1),  c_r = E_d c_l                     # mean diameter kept
    D_l' = c_l D_l, D_r' = c_r D_r, B' = E_b B

and ``E_max,syst = max(|cg_cw|, |cg_ccw|)`` (eq. 13), before and after (the same runs
dead-reckoned with the corrected parameters).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from odokit.calibration.runs import (
    RunWithTruth,
    check_robot,
    check_runs,
    total_turn,
    wheel_distances,
)
from odokit.core.checks import FloatArray, as_finite, as_positive_scalar
from odokit.core.kelly import Trajectory
from odokit.core.kinematics import integrate
from odokit.core.robot import DiffDrive
from odokit.core.stats import wrap_angle
from odokit.core.systematic import sensitivities
from odokit.errors import OdokitInputError

# the largest UMBmark square read, m (Borenstein's is 4 m; beyond, the end errors' sums
# of squares overflow long before)
MAX_SIDE = 1e4

__all__ = [
    "UMBmarkResult",
    "check_square",
    "endpoint_errors",
    "square_moves",
    "umbmark",
    "umbmark_from_errors",
]

# What makes a run a UMBmark square (Borenstein & Feng 1996: four legs joined by four
# 90 deg turns on the spot, all in one sense). Measured on the ground truth: the total turn
# within SQUARE_TURN_TOL of +-2 pi, and at least SQUARE_LEG_SHARE of the distance driven
# with a heading within SQUARE_HEADING_TOL of one of the four leg headings (start + k pi/2
# in the run's sense), each leg carrying at least a tenth of it. The bundled squares: turn
# 6.15-6.23 rad, 98-99 % on the legs; the bundled circles: 11-16 % (a uniform turn gives
# 4 * 2 * 0.25 / (2 pi) = 32 % at most).
SQUARE_TURN_TOL = 0.5  # rad
SQUARE_HEADING_TOL = 0.25  # rad
SQUARE_LEG_SHARE = 0.8


@dataclass(frozen=True)
class UMBmarkResult:
    """Everything UMBmark computes; lengths in m, angles in rad."""

    cg_cw: FloatArray
    cg_ccw: FloatArray
    alpha: float
    beta: float
    e_d: float
    e_b: float
    robot: DiffDrive
    emax_before: float
    emax_after: float | None
    side: float

    def as_dict(self) -> dict[str, object]:
        return {
            "wheel_base": self.robot.wheel_base,
            "left_diameter": self.robot.left_diameter,
            "right_diameter": self.robot.right_diameter,
            "alpha": self.alpha,
            "beta": self.beta,
            "e_d": self.e_d,
            "e_b": self.e_b,
            "cg_cw": self.cg_cw.tolist(),
            "cg_ccw": self.cg_ccw.tolist(),
            "emax_before": self.emax_before,
            "emax_after": self.emax_after,
            "side": self.side,
        }


def square_moves(side: float, wheel_base: float, sense: str, n: int = 20) -> FloatArray:
    """Wheel moves (K, 2) of a square driven by odometry: 4 x (leg in n parts, 90 deg turn)."""
    q = math.pi / 2 * wheel_base / 2 * (1.0 if sense == "ccw" else -1.0)
    leg = [(side / n, side / n)] * n
    return np.array(([*leg, (-q, q)]) * 4)


def check_square(run: RunWithTruth, name: str = "run") -> None:
    """Refuse a run whose ground truth is not a UMBmark square (the constants above)."""
    g = np.array(run.gt, dtype=float)
    g[:, 2] = np.unwrap(g[:, 2])  # a heading kept in (-pi, pi] turns 2 pi all the same
    turn = total_turn(run)
    sense = 1.0 if turn > 0 else -1.0
    ds = np.hypot(*np.diff(g[:, :2], axis=0).T)
    heading = 0.5 * (g[1:, 2] + g[:-1, 2]) - g[0, 2]
    total = float(ds.sum())
    share = [
        float(ds[np.abs(heading - sense * k * math.pi / 2) < SQUARE_HEADING_TOL].sum())
        / max(total, 1e-300)
        for k in range(4)
    ]
    if (
        abs(abs(turn) - 2 * math.pi) > SQUARE_TURN_TOL
        or sum(share) < SQUARE_LEG_SHARE
        or (min(share) < 0.1)
    ):
        legs = ", ".join(f"{x:.0%}" for x in share)
        raise OdokitInputError(
            f"Expected `{name}` to be a UMBmark square (a total turn of +-2 pi within "
            f"{SQUARE_TURN_TOL} rad and four legs at 90 deg carrying at least "
            f"{SQUARE_LEG_SHARE:.0%} of the distance), got a total turn of {turn:.3f} rad and "
            f"{sum(share):.0%} of {total:.3g} m on the legs ({legs})"
        )


def endpoint_errors(runs: Sequence[RunWithTruth], robot: DiffDrive) -> FloatArray:
    """``(true end) - (odometry end)`` of each run, shape (n, 3)."""
    check_robot(robot)
    runs = check_runs(runs, robot=robot)
    out = np.empty((len(runs), 3))
    for i, run in enumerate(runs):
        dl, dr = wheel_distances(run, robot)
        out[i] = run.gt[-1] - integrate(dl, dr, robot.wheel_base)[-1]
        out[i, 2] = wrap_angle(out[i, 2])  # the end heading's error, whatever its turns
    return out


def _coefficients(side: float, b: float) -> FloatArray:
    """d(cg_cw_x, cg_cw_y, cg_ccw_x, cg_ccw_y) / d(alpha, beta) on the nominal squares."""
    rows = []
    for sense in ("cw", "ccw"):
        m = square_moves(side, b, sense)
        s = sensitivities(Trajectory.from_wheels(m[:, 0], m[:, 1], b))
        d_alpha = s["wheel_base"][-1, :2] * (2.0 * b / math.pi)  # dB per unit alpha
        # beta from wheel scales +e (right), -e (left): e = beta B / (2 L)
        d_beta = (s["right_scale"][-1, :2] - s["left_scale"][-1, :2]) * (b / (2.0 * side))
        rows.append(np.stack((d_alpha, d_beta), axis=-1))
    return np.concatenate(rows)


def umbmark_from_errors(
    errors_cw: FloatArray, errors_ccw: FloatArray, robot: DiffDrive, side: float
) -> UMBmarkResult:
    """UMBmark from end-point errors ``(true - odometry)`` of each sense, shape (n, 2+)."""
    check_robot(robot)
    ecw = as_finite(errors_cw, "errors_cw")
    eccw = as_finite(errors_ccw, "errors_ccw")
    for name, e in (("errors_cw", ecw), ("errors_ccw", eccw)):
        if e.ndim != 2 or e.shape[1] < 2:
            raise OdokitInputError(
                f"Expected `{name}` to have shape (n, 2) or (n, 3) as [x, y(, theta)], got "
                f"{e.shape}"
            )
    if ecw.shape[0] == 0 or eccw.shape[0] == 0:
        raise OdokitInputError(
            "UMBmark needs runs in both senses: got "
            f"{ecw.shape[0]} clockwise and {eccw.shape[0]} counter-clockwise"
        )
    side = as_positive_scalar(side, "side")
    if not robot.wheel_base <= side <= MAX_SIDE:
        raise OdokitInputError(
            f"Expected `side` in {robot.wheel_base:g}..{MAX_SIDE:g} m (from the wheel base: a "
            f"smaller square is no square to drive; a larger one no test floor), got {side:g}"
        )
    cg_cw = ecw[:, :2].mean(axis=0)  # eqs. 5-6
    cg_ccw = eccw[:, :2].mean(axis=0)
    a = _coefficients(side, robot.wheel_base)
    (alpha, beta), *_ = np.linalg.lstsq(a, np.concatenate((cg_cw, cg_ccw)), rcond=None)
    b = robot.wheel_base
    sb = b * math.sin(beta / 2)
    if sb >= side:
        raise OdokitInputError(f"UMBmark: beta = {beta:.3g} rad is too large for side {side}")
    if not abs(alpha) < math.pi / 2:
        raise OdokitInputError(
            f"UMBmark: alpha = {alpha:.3g} rad (the turn error) must be smaller than 90 deg; "
            "are `errors_cw` and `errors_ccw` end-point errors of squares of this `side`?"
        )
    e_d = (side + sb) / (side - sb)  # eq. 9
    e_b = (math.pi / 2) / (math.pi / 2 - alpha)  # eq. 10 (Borenstein & Feng's form)
    c_l = 2.0 / (e_d + 1.0)  # eq. 11
    c_r = e_d * c_l  # eq. 12
    new = robot.with_parameters(
        wheel_base=e_b * b,
        left_diameter=c_l * robot.left_diameter,
        right_diameter=c_r * robot.right_diameter,
    )
    emax = max(float(np.hypot(*cg_cw)), float(np.hypot(*cg_ccw)))  # eq. 13
    return UMBmarkResult(
        cg_cw, cg_ccw, float(alpha), float(beta), float(e_d), float(e_b), new, emax, None, side
    )


def umbmark(
    runs: Sequence[RunWithTruth], robot: DiffDrive, side: float | None = None
) -> UMBmarkResult:
    """UMBmark from square runs with ground truth; the sense of each run from its turn.

    ``side`` defaults to a quarter of the mean odometry path length of the runs.
    """
    check_robot(robot)
    runs = check_runs(runs, robot=robot)
    if not runs:
        raise OdokitInputError("UMBmark needs square runs, got none")
    if side is not None:
        side = as_positive_scalar(side, "side")
    for i, r in enumerate(runs):
        check_square(r, f"runs[{i}]")
    cw = [r for r in runs if total_turn(r) <= 0]  # clockwise: the total turn is negative
    ccw = [r for r in runs if total_turn(r) > 0]
    if side is None:
        lengths = []
        for r in runs:
            dl, dr = wheel_distances(r, robot)
            lengths.append(float(np.sum(np.abs(dl + dr)) / 2))
        side = float(np.mean(lengths)) / 4
    res = umbmark_from_errors(endpoint_errors(cw, robot), endpoint_errors(ccw, robot), robot, side)
    after_cw = endpoint_errors(cw, res.robot)[:, :2].mean(axis=0)
    after_ccw = endpoint_errors(ccw, res.robot)[:, :2].mean(axis=0)
    emax_after = max(float(np.hypot(*after_cw)), float(np.hypot(*after_ccw)))
    return UMBmarkResult(
        res.cg_cw,
        res.cg_ccw,
        res.alpha,
        res.beta,
        res.e_d,
        res.e_b,
        res.robot,
        res.emax_before,
        emax_after,
        side,
    )

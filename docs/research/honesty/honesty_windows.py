"""The windows of the whole-trajectory likelihood: residuals, units, design (section 3).

Part of the prototype indexed by :mod:`model` (its docstring has the derivations).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from honesty_clock import F, aligned_ground_truth
from honesty_sources import UNIT_SOURCES
from numpy.typing import NDArray

from odokit.core.kelly import (
    Trajectory,
    propagate,
)
from odokit.core.kinematics import integrate
from odokit.core.robot import DiffDrive
from odokit.io.optiodom import OptiOdomRun


def relative_pose(p: F, a: F, b: F) -> F:
    """``(R(-th_a)(p_b - p_a), th_b - th_a)`` for index arrays ``a``, ``b``, shape (n, 3)."""
    d = p[b, :2] - p[a, :2]
    c, s = np.cos(p[a, 2]), np.sin(p[a, 2])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], p[b, 2] - p[a, 2]], 1)


def lever_arm_correct(gt: F, lever: F) -> F:
    """Axle-centre pose from the marker's: ``p_axle = p_m - (R(th) - I) l``.

    The tracked rigid body's origin sits at ``l`` (robot frame) from the axle centre, so
    ``p_m = p_axle + R(th) l``; the ground truth is given relative to the start pose,
    ``p_m,rel = p_axle,rel + (R(th_rel) - I) l`` (the heading is unaffected).
    """
    out = gt.copy()
    c, s = np.cos(gt[:, 2]), np.sin(gt[:, 2])
    out[:, 0] -= (c - 1) * lever[0] - s * lever[1]
    out[:, 1] -= s * lever[0] + (c - 1) * lever[1]
    return out


def lever_arm_columns(gt: F, a: F, b: F) -> F:
    """``d r / d l`` for the window residuals, shape (n, 3, 2).

    The corrected relative position is ``R(-th_a)[(p_b - p_a) - (R_b - R_a) l]``, and
    ``R(-th_a)(R_b - R_a) = R(dth) - I``: the residual moves by ``-(R(dth) - I) l``. Written
    as ``r0 = X beta + ...`` with ``r0`` the uncorrected residual, the column is
    ``+(R(dth) - I)``.
    """
    dth = gt[b, 2] - gt[a, 2]
    out = np.zeros((a.size, 3, 2))
    out[:, 0, 0] = np.cos(dth) - 1
    out[:, 0, 1] = -np.sin(dth)
    out[:, 1, 0] = np.sin(dth)
    out[:, 1, 1] = np.cos(dth) - 1
    return out


def window_bounds(n: int, w: int, rate: F | None = None) -> tuple[F, F]:
    """Start and end sample indices of non-overlapping windows of about ``w`` samples, one
    sample skipped between windows (no shared ground-truth sample).

    With ``rate`` (|heading rate| per sample, length n + 1) every boundary is moved, within
    +-w/4, to the sample turning least: a residual whose ends fall inside a 1 rad/s spot
    turn changes by 1 mrad per ms of clock error, so boundaries in turns would turn clock
    errors into spurious heading noise (found with the synthetic check).
    """
    if rate is None:
        a = np.arange(0, n - w + 1, w + 1)
        return a, a + w
    q = max(1, w // 4)
    cuts = [0]
    while cuts[-1] + w + 1 + q <= n:
        lo, hi = cuts[-1] + w - q, min(cuts[-1] + w + q, n - 1)
        k = lo + int(np.argmin(rate[lo : hi + 1]))
        cuts.append(k)
        cuts.append(k + 1)  # next window starts one sample later
    a = np.array(cuts[0::2][: len(cuts) // 2])
    b = np.array(cuts[1::2][: a.size])
    return a, b


def perturbed(robot: DiffDrive, delta: F) -> DiffDrive:
    return robot.with_parameters(
        left_diameter=robot.left_diameter * (1 + delta[0]),
        right_diameter=robot.right_diameter * (1 + delta[1]),
        wheel_base=robot.wheel_base * (1 + delta[2]),
    )


def odometry(run: OptiOdomRun, robot: DiffDrive) -> F:
    dl, dr = run.wheel_distances(robot)
    return integrate(dl, dr, robot.wheel_base)


def parameter_jacobian(run: OptiOdomRun, robot: DiffDrive, a: F, b: F, h: float = 1e-6) -> F:
    """``d q_o / d delta`` for windows ``(a, b)`` by central differences, shape (n, 3, 3).

    The residual is ``q_gt - q_o``; a true parameter ``(1 + delta)`` times the assumed one
    makes the truth differ from odometry by ``+J delta`` to first order, so ``Z = J``.
    """
    out = np.empty((a.size, 3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        qp = relative_pose(odometry(run, perturbed(robot, e)), a, b)
        qm = relative_pose(odometry(run, perturbed(robot, -e)), a, b)
        out[:, :, j] = (qp - qm) / (2 * h)
    return out


def gt_noise_units(qgt: F) -> tuple[F, F]:
    """Unit covariances of the window residual from ground-truth noise at both ends.

    White noise ``N(0, s_p^2 I)`` on each position and ``N(0, s_h^2)`` on each heading.
    ``d q / d p_b = R(-th_a)``, ``d q / d p_a = -R(-th_a)``: isotropic noise stays
    ``s_p^2 I`` in any frame, so the position part is ``2 s_p^2 diag(1, 1, 0)``.
    ``d q / d th_a = (dy, -dx, -1)`` (``dx, dy`` the relative position) and ``d q / d th_b
    = (0, 0, 1)``: heading part ``s_h^2 (g g^T + e3 e3^T)``.
    """
    n = qgt.shape[0]
    up = np.zeros((n, 3, 3))
    up[:, 0, 0] = up[:, 1, 1] = 2.0
    g = np.stack([qgt[:, 1], -qgt[:, 0], -np.ones(n)], 1)
    uh = np.einsum("ni,nj->nij", g, g)
    uh[:, 2, 2] += 1.0
    return up, uh


@dataclass
class Windows:
    """Windowed residuals of a set of runs at a linearization point.

    Attributes
    ----------
    run : (n,) run index of each window (sorted)
    r : (n, 3) residuals ``q_gt - q_o`` (clock aligned at ``taus``, no lever-arm correction)
    x : (n, 3, p) fixed-effect design: delta (3), lever arm (2), one clock column per run
    z : (n, 3, 3) random-effect design (``J_delta``)
    units : name -> (n, 3, 3) unit covariance of each variance parameter
    duration : (n,) window durations, s
    robot, taus : the linearization point (taus: clocks, (n_runs, 3))
    """

    run: NDArray[np.int64]
    r: F
    x: F
    z: F
    units: dict[str, F]
    duration: F
    robot: DiffDrive
    taus: F
    starts: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def n_runs(self) -> int:
        return int(self.taus.shape[0])


def build_windows(
    runs: Sequence[OptiOdomRun],
    robot: DiffDrive,
    clocks: F,
    window: int = 100,
    names: Sequence[str] = ("k_sym", "k_left", "k_right", "turn", "turn_disp", "along", "per_time"),
) -> Windows:
    """Windowed residuals, designs and unit covariances (see :class:`Windows`).

    ``clocks`` is (n_runs, 3): offset ``tau`` (s), rate (dimensionless) and reference time
    ``tc`` of each run. Clock columns: ``d r / d tau`` and ``d r / d rate`` by central
    differences of the interpolated ground truth (h = 0.01 s; rate per 1e-3); a run's
    refinements then enter linearly as fixed effects (two per run).
    """
    clocks = np.asarray(clocks, dtype=float)
    nr = len(runs)
    p = 5 + 2 * nr
    rr, xx, zz, runi, dur = [], [], [], [], []
    units: dict[str, list[F]] = {k: [] for k in (*names, "gt_pos", "gt_head")}
    srcs = {k: UNIT_SOURCES[k]() for k in names}
    for i, run in enumerate(runs):
        tau, rate, tc = clocks[i]
        n = run.ticks_left.shape[0]
        dl0, dr0 = run.wheel_distances(robot)
        w_abs = np.abs(
            np.convolve(np.r_[0.0, (dr0 - dl0) / robot.wheel_base], np.ones(5) / 5, "same")
        )
        a, b = window_bounds(n, window, w_abs)
        gt = aligned_ground_truth(run, tau, rate, tc)
        qgt = relative_pose(gt, a, b)
        qo = relative_pose(odometry(run, robot), a, b)
        x = np.zeros((a.size, 3, p))
        x[:, :, :3] = parameter_jacobian(run, robot, a, b)
        x[:, :, 3:5] = lever_arm_columns(gt, a, b)
        for col, (dtau, drate) in ((5 + 2 * i, (0.01, 0.0)), (6 + 2 * i, (0.0, 1e-5))):
            hp = relative_pose(aligned_ground_truth(run, tau + dtau, rate + drate, tc), a, b)
            hm = relative_pose(aligned_ground_truth(run, tau - dtau, rate - drate, tc), a, b)
            x[:, :, col] = (hp - hm) / (2 * (dtau + drate / 1e-3))
        rr.append(qgt - qo)
        xx.append(x)
        zz.append(x[:, :, :3].copy())
        runi.append(np.full(a.size, i))
        dur.append(run.t[b] - run.t[a])
        dl, dr = run.wheel_distances(robot)
        for k in names:
            cov = np.empty((a.size, 3, 3))
            for j in range(a.size):
                traj = Trajectory.from_wheels(
                    dl[a[j] : b[j]],
                    dr[a[j] : b[j]],
                    robot.wheel_base,
                    dt=np.diff(run.t[a[j] : b[j] + 1]),
                )
                cov[j] = propagate(traj, srcs[k], engine="numpy").cov
            units[k].append(cov)
        up, uh = gt_noise_units(qgt)
        units["gt_pos"].append(up)
        units["gt_head"].append(uh)
        # constant diagonal growth: diag(q_p, q_p, q_h) per second of the window
        tw = (run.t[b] - run.t[a])[:, None, None]
        units.setdefault("cd_pos", []).append(tw * np.diag([1.0, 1.0, 0.0]))
        units.setdefault("cd_head", []).append(tw * np.diag([0.0, 0.0, 1.0]))
    return Windows(
        np.concatenate(runi),
        np.concatenate(rr),
        np.concatenate(xx),
        np.concatenate(zz),
        {k: np.concatenate(v) for k, v in units.items()},
        np.concatenate(dur),
        robot,
        clocks,
    )

"""Per-run blocks of the standstill likelihood: derivations 1-5 and 7 of
:mod:`odokit.calibration.error_fit` (notation there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from odokit.calibration.runs import RunWithTruth, start_velocity, wheel_distances
from odokit.core.checks import FloatArray
from odokit.core.error_model import ErrorSource, SlipNoise, WheelNoise
from odokit.core.kelly import Trajectory, propagate, transition_matrix
from odokit.core.robot import DiffDrive
from odokit.core.stats import wrap_angle
from odokit.core.systematic import sensitivities

__all__ = [
    "FIXED_EFFECTS",
    "MIN_STANDSTILL_SAMPLES",
    "ROBOT_TERMS",
    "STANDSTILL_MAX_SPEED",
    "STANDSTILL_MAX_TURN_RATE",
    "VARIANCE_TERMS",
    "VELOCITY_HALF_WIDTH",
    "Block",
    "build_block",
    "joint_from_history",
    "observed_points",
    "standstill_intervals",
    "unit_sources",
]

# A standstill: both wheels' tick increments zero for at least this many samples ...
MIN_STANDSTILL_SAMPLES = 5
# ... and the GT's net motion over the interval below these rates times its duration (the
# net motion, as the sample-to-sample GT speed is dominated by its ~1 mm noise): m/s, rad/s.
STANDSTILL_MAX_SPEED = 0.01
STANDSTILL_MAX_TURN_RATE = 0.05
# derivation 3b: the odometry's velocity by central differences over this many samples
# each side
VELOCITY_HALF_WIDTH = 2

# variance terms (their standard deviations are the parameters) and fixed effects
ROBOT_TERMS = ("k_left", "k_right", "along", "turn_along", "turn_heading")
VARIANCE_TERMS = (*ROBOT_TERMS, "gt_pos", "gt_head", "tau")
FIXED_EFFECTS = ("mu_tau", "lever_x", "lever_y")


def unit_sources() -> dict[str, ErrorSource]:
    """The robot's error sources at unit standard deviation, keyed by parameter name."""
    return {
        "k_left": WheelNoise(1.0, 0.0),
        "k_right": WheelNoise(0.0, 1.0),
        "along": SlipNoise(along=1.0),
        "turn_along": SlipNoise(turn_along=1.0),
        "turn_heading": SlipNoise(turn_heading=1.0),
    }


def joint_from_history(p: FloatArray, poses: FloatArray) -> FloatArray:
    """Joint covariance of the errors at K points from their marginal covariances.

    Parameters
    ----------
    p : ndarray, shape (K, 3, 3)
        Covariance history at the points, in time order.
    poses : ndarray, shape (K, 3)
        Odometry poses at the points.

    Returns
    -------
    ndarray, shape (3K, 3K)
        Blocks ``P(s) Phi(t, s)^T`` for ``s <= t`` (derivation 1).
    """
    k = p.shape[0]
    out = np.zeros((3 * k, 3 * k))
    for a in range(k):
        out[3 * a : 3 * a + 3, 3 * a : 3 * a + 3] = p[a]
        for b in range(a + 1, k):
            c = p[a] @ transition_matrix(poses[b], poses[a]).T  # derivation 1
            out[3 * a : 3 * a + 3, 3 * b : 3 * b + 3] = c
            out[3 * b : 3 * b + 3, 3 * a : 3 * a + 3] = c.T
    res: FloatArray = 0.5 * (out + out.T)
    return res


def standstill_intervals(run: RunWithTruth) -> list[tuple[int, int]]:
    """The run's standstill intervals ``(a, b)``: poses ``a..b`` equal in the odometry.

    Both wheels' tick increments zero for ``>= MIN_STANDSTILL_SAMPLES`` consecutive samples
    ``a..b-1`` (tick sample ``i`` is the cycle ending at pose ``i + 1``), and the GT's net
    displacement over the interval below ``STANDSTILL_MAX_SPEED`` and
    ``STANDSTILL_MAX_TURN_RATE`` times its duration. Intervals whose midpoint is the origin
    are left out (the errors there are zero by construction).
    """
    t, gt = np.asarray(run.t, float), np.asarray(run.gt, float)
    z = (np.asarray(run.ticks_left) == 0) & (np.asarray(run.ticks_right) == 0)
    d = np.diff(np.r_[0, z.astype(int), 0])
    out = []
    for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True):
        if b - a < MIN_STANDSTILL_SAMPLES or (a + b) // 2 == 0:
            continue
        dur = t[b] - t[a]
        g = gt[b] - gt[a]
        if (
            math.hypot(g[0], g[1]) < STANDSTILL_MAX_SPEED * dur
            and abs(g[2]) < STANDSTILL_MAX_TURN_RATE * dur
        ):
            out.append((int(a), int(b)))
    return out


def observed_points(
    t: FloatArray, intervals: list[tuple[int, int]], every: float | None
) -> np.ndarray:
    """Pose indices of the observed points: the standstill midpoints; with ``every``, also
    the samples nearest to every ``every`` seconds of encoder time after the start and the
    last pose, leaving out those inside a standstill interval (its midpoint stands for it);
    the last pose alone when nothing else is left."""
    idx = {(a + b) // 2 for a, b in intervals}
    if every is not None:
        grid = np.searchsorted(t, t[0] + every * np.arange(1, int((t[-1] - t[0]) / every) + 1))
        rest = np.zeros(t.size, dtype=bool)
        for a, b in intervals:
            rest[a : b + 1] = True
        idx |= {int(i) for i in np.r_[grid, t.size - 1] if 0 < i < t.size and not rest[i]}
    if not idx:  # fall back to the last pose (the robot is at rest there)
        idx = {t.size - 1}
    return np.array(sorted(idx), dtype=np.int64)


def odometry_velocity(t: FloatArray, poses: FloatArray, idx: np.ndarray) -> FloatArray:
    """The odometry's velocity at the samples ``idx`` (derivation 3b), (K, 3), m/s and rad/s:
    central differences over ``VELOCITY_HALF_WIDTH`` samples each side (one-sided at the
    ends); zero where the samples coincide in time."""
    lo = np.maximum(idx - VELOCITY_HALF_WIDTH, 0)
    hi = np.minimum(idx + VELOCITY_HALF_WIDTH, t.size - 1)
    dt = (t[hi] - t[lo])[:, None]
    dp = poses[hi] - poses[lo]
    out: FloatArray = np.divide(dp, dt, out=np.zeros_like(dp), where=dt > 0)
    return out


def standstill_scatter(gt: FloatArray, intervals: list[tuple[int, int]]) -> tuple[FloatArray, int]:
    """GT scatter at rest (derivation 7): per coordinate the sum of squared deviations of
    the GT samples strictly inside each interval from their interval mean, and its degrees
    of freedom (samples - 1, summed over the intervals)."""
    ss, dof = np.zeros(3), 0
    for a, b in intervals:
        g = gt[a + 1 : b]  # poses a..b are equal; keep the inner ones
        if g.shape[0] >= 2:
            ss += ((g - g.mean(axis=0)) ** 2).sum(axis=0)
            dof += g.shape[0] - 1
    return ss, dof


@dataclass(frozen=True)
class Block:
    """Everything the likelihood needs from one run, at unit scale.

    Attributes
    ----------
    idx : ndarray, shape (K,)
        Pose indices of the observed points (standstill midpoints, or the last pose).
    y : ndarray, shape (3K,)
        Errors GT - odometry at the points (heading wrapped).
    units : dict
        Term name -> (3K, 3K) unit covariance of a variance term (derivations 1-3).
    jsys : ndarray, shape (3K, 3)
        Sensitivity to the relative systematic parameters (derivation 5).
    x : ndarray, shape (3K, 3)
        Fixed-effect columns: start-clock mean (s), lever arm x, y (m) (derivations 3, 4).
    ss : ndarray, shape (3,)
        GT sums of squares at rest per coordinate, with ``dof`` degrees of freedom each.
    odo, gt : ndarray, shape (K + 1, 3)
        Odometry and GT poses at the origin, then at the observed points.
    """

    idx: np.ndarray
    y: FloatArray
    units: dict[str, FloatArray]
    jsys: FloatArray
    x: FloatArray
    ss: FloatArray
    dof: int
    odo: FloatArray
    gt: FloatArray

    @property
    def size(self) -> int:
        return int(self.y.size)


def build_block(
    run: RunWithTruth, robot: DiffDrive, *, at_end: bool = False, every: float | None = None
) -> Block:
    """The block of one run (derivations 1-5, 7); ``at_end``: at its last pose only;
    ``every``: points along the motion too, one every ``every`` seconds (derivation 3b)."""
    dl, dr = wheel_distances(run, robot)
    traj = Trajectory.from_wheels(dl, dr, robot.wheel_base)
    odo, gt = traj.poses, np.asarray(run.gt, dtype=float)
    t = np.asarray(run.t, dtype=float)
    intervals = [] if at_end else standstill_intervals(run)
    idx = observed_points(t, intervals, None if at_end else every)
    k = idx.size
    e = gt[idx] - odo[idx]
    e[:, 2] = wrap_angle(e[:, 2])
    units = {
        name: joint_from_history(np.asarray(propagate(traj, src).covs)[idx], odo[idx])
        for name, src in unit_sources().items()
    }  # derivation 1
    ph0 = transition_matrix(odo[idx], odo[0]).reshape(3 * k, 3)  # (3K, 3)
    for name, dg in (("gt_pos", np.diag([1.0, 1.0, 0.0])), ("gt_head", np.diag([0.0, 0.0, 1.0]))):
        units[name] = np.kron(np.eye(k), dg) + ph0 @ dg @ ph0.T  # derivation 2
    g = ph0 @ start_velocity(run) - odometry_velocity(t, odo, idx).ravel()  # derivation 3b
    units["tau"] = np.outer(g, g)  # derivation 3
    x = np.zeros((3 * k, 3))
    x[:, 0] = -g  # derivation 3
    for a, th in enumerate(gt[idx, 2]):
        c, s = math.cos(th), math.sin(th)
        x[3 * a : 3 * a + 2, 1:] = [[c - 1, -s], [s, c - 1]]  # derivation 4
    sens = sensitivities(traj, ("left_scale", "right_scale", "wheel_base"))
    jsys = np.stack(
        [
            sens["left_scale"][idx],
            sens["right_scale"][idx],
            sens["wheel_base"][idx] * robot.wheel_base,
        ],
        axis=-1,
    ).reshape(3 * k, 3)  # derivation 5, relative parameters
    ss, dof = standstill_scatter(gt, intervals)
    at = np.r_[0, idx]
    return Block(idx, e.ravel(), units, jsys, x, ss, dof, odo[at], gt[at])

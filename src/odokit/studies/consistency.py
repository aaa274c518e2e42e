"""Is odokit's covariance honest in a filter? Measured on the bundled real robot.

Held-out runs (the circular and straight-line/turn sets, not used for calibration), the
trajectory-calibrated parameters and the fitted noise constants of
:mod:`odokit.studies.real_robot`. Fixes are taken from the ground truth every
``fix_every`` seconds with added Gaussian noise of known size (seeded); between fixes the
EKF predicts with odometry. At every sample the normalized estimation error squared
``NEES = e^T (P + S_gt)^-1 e`` of the predicted pose against the ground truth (heading
error wrapped; ``S_gt`` the ground truth's own noise) is collected: a consistent filter
has mean NEES 3 and 95 % of the samples below ``chi2_3(0.95) = 7.815``.

The same is measured with a constant diagonal process noise per second of the kind ROS
drivers publish, its two constants (position, heading) chosen on the same data by maximum
likelihood over a grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odokit.calibration.runs import GROUND_TRUTH_SIGMA
from odokit.core.ekf import Fix, run_with_fixes
from odokit.core.error_model import WheelNoise
from odokit.core.robot import DiffDrive
from odokit.core.stats import CHI2_3DOF_95, ground_truth_cov, nees
from odokit.io.optiodom import OptiOdomRun, bundled_set_dirs, read_set
from odokit.studies.real_robot import run_study

__all__ = ["ConsistencyResult", "measure"]

GT_SIGMA = np.array(GROUND_TRUTH_SIGMA)


@dataclass(frozen=True)
class ConsistencyResult:
    model: str
    nees_mean: float
    inside_95: float
    samples: int
    parameters: dict[str, float]
    nees_early: float  # first quarter of each gap between fixes
    nees_late: float  # last quarter of each gap

    def as_dict(self) -> dict[str, object]:
        return {
            "model": self.model,
            "nees_mean": self.nees_mean,
            "inside_95": self.inside_95,
            "samples": self.samples,
            "nees_early": self.nees_early,
            "nees_late": self.nees_late,
            "parameters": self.parameters,
        }


def _result(
    model: str, v: np.ndarray, phase: np.ndarray, params: dict[str, float]
) -> ConsistencyResult:
    return ConsistencyResult(
        model,
        float(v.mean()),
        float(np.mean(v <= CHI2_3DOF_95)),
        int(v.size),
        params,
        float(v[phase < 0.25].mean()),
        float(v[phase >= 0.75].mean()),
    )


def _fixes(
    run: OptiOdomRun, every: int, sigma: np.ndarray, rng: np.random.Generator, position_only: bool
) -> list[tuple[int, Fix]]:
    out = []
    m = 2 if position_only else 3
    for k in range(every, run.ticks_left.shape[0], every):
        z = run.gt[k, :m] + rng.normal(0.0, sigma[:m])
        out.append((k, Fix(float(run.t[k]), z, np.diag(sigma[:m] ** 2))))
    return out


def _nees(run: OptiOdomRun, poses: np.ndarray, covs: np.ndarray) -> np.ndarray:
    return nees(run.gt[1:] - poses[1:], covs[1:] + ground_truth_cov(GT_SIGMA))


def _run_all(
    runs: list[OptiOdomRun],
    robot: DiffDrive,
    fixes: list[list[tuple[int, Fix]]],
    sigma: np.ndarray,
    noise: WheelNoise | None = None,
    constant_q: tuple[float, float] | None = None,
) -> tuple[np.ndarray, float]:
    nees, loglik = [], 0.0
    for run, fx in zip(runs, fixes, strict=True):
        dl, dr = run.wheel_distances(robot)
        poses, covs = run_with_fixes(
            dl,
            dr,
            np.diff(run.t),
            robot,
            fx,
            noise=noise,
            constant_q=constant_q,
            cov0=np.diag(sigma**2),
        )
        v = _nees(run, poses, covs)
        nees.append(v)
        c = covs[1:] + ground_truth_cov(GT_SIGMA)
        loglik -= 0.5 * float(np.sum(v + np.linalg.slogdet(c)[1]))
    return np.concatenate(nees), loglik


# the constant diagonal's grid: half decades of q_position_per_s and q_heading_per_s
Q_POSITION_GRID = 10.0 ** np.arange(-11.0, -2.9, 0.5)
Q_HEADING_GRID = 10.0 ** np.arange(-9.0, -1.9, 0.5)


def _best_constant(
    runs: list[OptiOdomRun], robot: DiffDrive, fixes: list[list[tuple[int, Fix]]], sg: np.ndarray
) -> tuple[float, float, np.ndarray]:
    """The grid point of :data:`Q_POSITION_GRID` x :data:`Q_HEADING_GRID` of largest
    likelihood, by ascent on the grid from its middle (to the best of the 8 neighbours until
    none is better): the log-likelihood is unimodal on the grid (on the bundled runs the
    ascent ends where the whole grid's best is, evaluating 20-30 of its 255 points)."""
    seen: dict[tuple[int, int], tuple[np.ndarray, float]] = {}

    def at(ij: tuple[int, int]) -> float:
        if ij not in seen:
            q = (float(Q_POSITION_GRID[ij[0]]), float(Q_HEADING_GRID[ij[1]]))
            seen[ij] = _run_all(runs, robot, fixes, sg, constant_q=q)
        return seen[ij][1]

    here = (Q_POSITION_GRID.size // 2, Q_HEADING_GRID.size // 2)
    while True:
        near = [
            (here[0] + a, here[1] + b)
            for a in (-1, 0, 1)
            for b in (-1, 0, 1)
            if 0 <= here[0] + a < Q_POSITION_GRID.size and 0 <= here[1] + b < Q_HEADING_GRID.size
        ]
        best = max(near, key=lambda ij: (at(ij), ij == here))
        if best == here:
            break
        here = best
    qp, qt = float(Q_POSITION_GRID[here[0]]), float(Q_HEADING_GRID[here[1]])
    return qp, qt, seen[here][0]


def measure(
    fix_every: float = 5.0,
    sigma: tuple[float, float, float] = (0.01, 0.01, 0.02),
    position_only: bool = False,
    seed: int = 8,
) -> list[ConsistencyResult]:
    """NEES of odokit's covariance and of the best constant diagonal, held-out runs."""
    study = run_study()
    robot = study.trajectory.robot
    noise = WheelNoise(study.noise.k_left, study.noise.k_right)
    runs = [
        r for k in ("circular", "ivanjko") for d in bundled_set_dirs(k) for r in read_set(d).runs
    ]
    sg = np.asarray(sigma, dtype=float)
    rng = np.random.default_rng(seed)
    every = max(1, round(fix_every / 0.05))
    fixes = [_fixes(r, every, sg, rng, position_only) for r in runs]
    out = []
    # where each sample sits in its gap between fixes: 0 just after a fix, up to 1
    phase = np.concatenate(
        [(np.arange(1, r.ticks_left.shape[0] + 1) % every) / every for r in runs]
    )
    v, _ = _run_all(runs, robot, fixes, sg, noise=noise)
    out.append(_result("odokit", v, phase, {"k_left": noise.k_left, "k_right": noise.k_right}))
    qp, qt, vv = _best_constant(runs, robot, fixes, sg)
    out.append(
        _result("constant diagonal", vv, phase, {"q_position_per_s": qp, "q_heading_per_s": qt})
    )
    return out

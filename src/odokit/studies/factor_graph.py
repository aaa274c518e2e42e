"""odokit's covariance in a pose graph (GTSAM), measured on the bundled real robot.

The circular runs of the bundled robot (not used for calibration), the trajectory-calibrated
parameters and the noise constants fitted on the squares (:mod:`odokit.studies.real_robot`).
A keyframe every ``keyframe_every`` seconds; between consecutive keyframes a
``BetweenFactorPose2`` whose measurement is the dead-reckoned relative pose of the window
and whose noise is the window's covariance from :func:`odokit.dead_reckon` (started at the
origin, so in the frame of the first keyframe) turned into GTSAM's between-factor tangent,
``[x, y, theta]`` in the frame of the end of the window
(:func:`odokit.core.relative.between_factor_covariance`), plus a floor of
``(0.1 mm)^2, (0.1 mm)^2, (0.1 mrad)^2`` so that a window without motion stays invertible.
Absolute fixes: a ``PriorFactorPose2`` at the first keyframe and every ``fix_every`` seconds,
the ground truth plus seeded Gaussian noise of ``sigma`` (1 cm, 0.02 rad), with that noise.

Levenberg-Marquardt from the odometry chain; ``gtsam.Marginals`` gives each keyframe's
covariance in its body frame, turned into world coordinates. Scored at the keyframes that
carry no fix: ``NEES = e^T (P + S_gt)^-1 e`` of the ground-truth error (heading wrapped,
``S_gt`` the ground truth's own noise); consistent: mean 3, 95 % below 7.815.

The baseline is the same graph with a constant diagonal between-factor covariance
``diag(q_xy, q_xy, q_theta) * dt``, the kind ROS drivers publish, with ``q_xy``,
``q_theta`` the maximum-likelihood fit to the same runs' between residuals (the relative
ground truth against the odometry, with the ground truth's noise), i.e. tuned on the data
it is scored on.

Needs the optional extra ``odokit[graph]`` (``gtsam``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize

from odokit.calibration.runs import GROUND_TRUTH_SIGMA
from odokit.core.checks import FloatArray
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.error_model import WheelNoise
from odokit.core.relative import (
    between_factor_covariance,
    body_to_world_covariance,
    relative_covariance,
    relative_pose,
)
from odokit.core.robot import DiffDrive
from odokit.core.stats import CHI2_3DOF_95, ground_truth_cov, nees, wrap_angle
from odokit.errors import OdokitInputError
from odokit.io.optiodom import OptiOdomRun, bundled_set_dirs, read_set
from odokit.studies.real_robot import RealRobotStudy, run_study

__all__ = [
    "GraphResult",
    "Window",
    "build_graph",
    "fit_constant",
    "import_gtsam",
    "measure",
    "score",
    "windows",
]

GT_SIGMA = np.array(GROUND_TRUTH_SIGMA)
FLOOR = np.diag([1e-4**2, 1e-4**2, 1e-4**2])  # m^2, m^2, rad^2
SAMPLE_PERIOD = 0.05  # s, the bundled runs' cycle


def import_gtsam() -> Any:
    """The ``gtsam`` module, or an :class:`OdokitInputError` saying how to install it."""
    try:
        import gtsam
    except ImportError as exc:
        raise OdokitInputError(
            "the factor graph needs GTSAM: pip install 'odokit[graph]' (gtsam >= 4.2)"
        ) from exc
    return gtsam


@dataclass(frozen=True)
class Window:
    """The odometry between two keyframes ``a < b`` (sample indices of the run)."""

    a: int
    b: int
    dt: float  # s
    rel: FloatArray  # (3,) dead-reckoned relative pose, frame of keyframe a
    cov: FloatArray  # (3, 3) its covariance, GTSAM's between tangent (end frame), with FLOOR


@dataclass(frozen=True)
class GraphResult:
    model: str
    nees_mean: float
    inside_95: float
    keyframes: int  # scored (without a fix)
    gaps: int  # stretches between consecutive fixes
    run_means: FloatArray  # mean NEES of each run
    components: FloatArray  # mean e_i^2 / P_ii for x, y, theta (1 when consistent)
    parameters: dict[str, float]

    def as_dict(self) -> dict[str, object]:
        return {
            "model": self.model,
            "nees_mean": self.nees_mean,
            "inside_95": self.inside_95,
            "keyframes": self.keyframes,
            "gaps": self.gaps,
            "components": self.components.tolist(),
            "parameters": self.parameters,
        }


def windows(
    d_left: FloatArray,
    d_right: FloatArray,
    t: FloatArray,
    robot: DiffDrive | float,
    noise: WheelNoise,
    every: int,
) -> list[Window]:
    """The between measurements of a log (``t`` shape (N + 1,)), a keyframe every ``every``."""
    out = []
    for a in range(0, d_left.shape[0] - every + 1, every):
        b = a + every
        r = dead_reckon(d_left[a:b], d_right[a:b], robot, noise=noise)
        cov = between_factor_covariance(r.pose, r.cov) + FLOOR
        out.append(Window(a, b, float(t[b] - t[a]), r.pose, cov))
    return out


def build_graph(
    fixes: dict[int, tuple[FloatArray, FloatArray]],
    wins: list[Window],
    covs: list[FloatArray] | None = None,
) -> tuple[Any, Any]:
    """The factor graph and its initial values (the odometry chain from the first fix).

    Parameters
    ----------
    fixes : dict of int to (ndarray shape (3,), ndarray shape (3, 3))
        Keyframe number to an absolute fix, pose ``[x, y, theta]`` and its covariance in
        the pose's body frame (GTSAM's prior tangent); must hold keyframe 0. Keyframe
        ``i`` (key ``i``) is the start of ``wins[i]``.
    wins : list of Window
        Consecutive between measurements (:func:`windows`).
    covs : list of ndarray shape (3, 3), optional
        Replaces the windows' own between covariances (the constant baseline).

    Returns
    -------
    (gtsam.NonlinearFactorGraph, gtsam.Values)
    """
    if 0 not in fixes:
        raise OdokitInputError("Expected `fixes` to hold keyframe 0 (the graph's anchor)")
    if covs is not None and len(covs) != len(wins):
        raise OdokitInputError(f"Expected {len(wins)} `covs`, one per window, got {len(covs)}")
    gtsam = import_gtsam()
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    for i, (z, c) in fixes.items():
        graph.add(
            gtsam.PriorFactorPose2(i, gtsam.Pose2(*z), gtsam.noiseModel.Gaussian.Covariance(c))
        )
    pose = gtsam.Pose2(*fixes[0][0])
    values.insert(0, pose)
    for i, w in enumerate(wins):
        c = w.cov if covs is None else covs[i]
        z = gtsam.Pose2(*w.rel)
        graph.add(gtsam.BetweenFactorPose2(i, i + 1, z, gtsam.noiseModel.Gaussian.Covariance(c)))
        pose = pose.compose(z)
        values.insert(i + 1, pose)
    return graph, values


def _solve(graph: Any, values: Any, keys: list[int]) -> tuple[FloatArray, FloatArray]:
    """Optimized poses and their world-frame marginal covariances at ``keys``."""
    gtsam = import_gtsam()
    params = gtsam.LevenbergMarquardtParams()
    params.setRelativeErrorTol(1e-10)
    params.setAbsoluteErrorTol(1e-10)
    params.setMaxIterations(100)
    result = gtsam.LevenbergMarquardtOptimizer(graph, values, params).optimize()
    marg = gtsam.Marginals(graph, result)
    poses = np.array(
        [[result.atPose2(k).x(), result.atPose2(k).y(), result.atPose2(k).theta()] for k in keys]
    )
    body = np.array([marg.marginalCovariance(k) for k in keys])
    return poses, body_to_world_covariance(poses, body)


def _fixes(
    run: OptiOdomRun,
    wins: list[Window],
    fix_every: int,
    sigma: FloatArray,
    rng: np.random.Generator,
) -> dict[int, tuple[FloatArray, FloatArray]]:
    c = np.diag(sigma**2)
    samples = [0] + [w.b for w in wins]
    return {
        i: (run.gt[k] + rng.normal(0.0, sigma), c)
        for i, k in enumerate(samples)
        if i % fix_every == 0
    }


def _gt_residuals(run: OptiOdomRun, wins: list[Window]) -> tuple[FloatArray, FloatArray]:
    """Between residuals of the ground truth, end frame, and their covariance from its noise."""
    a = run.gt[[w.a for w in wins]]
    b = run.gt[[w.b for w in wins]]
    z = np.array([w.rel for w in wins])
    gt_rel = relative_pose(a, b)
    e = relative_pose(z, gt_rel)  # first order: Log(z^-1 gt_rel) for small errors
    e[:, 2] = wrap_angle(e[:, 2])
    s = ground_truth_cov(GT_SIGMA)
    c = between_factor_covariance(z, relative_covariance(a, s, b, s))
    return e, c


def fit_constant(runs_wins: list[tuple[OptiOdomRun, list[Window]]]) -> tuple[float, float]:
    """Maximum-likelihood ``(q_xy, q_theta)`` per second of a constant diagonal (plus FLOOR)."""
    res = [_gt_residuals(r, w) for r, w in runs_wins]
    e = np.concatenate([x[0] for x in res])
    cg = np.concatenate([x[1] for x in res])
    dt = np.concatenate([[x.dt for x in w] for _, w in runs_wins])

    def nll(z: FloatArray) -> float:
        q = np.exp(z)
        c = cg + FLOOR + np.einsum("n,ij->nij", dt, np.diag([q[0], q[0], q[1]]))
        return 0.5 * float(np.sum(nees(e, c) + np.linalg.slogdet(c)[1]))

    best = minimize(
        nll,
        np.log([1e-6, 1e-5]),
        method="Nelder-Mead",
        bounds=[(math.log(1e-14), 0.0)] * 2,
        options={"xatol": 1e-4, "fatol": 1e-6},
    )
    return float(np.exp(best.x[0])), float(np.exp(best.x[1]))


def score(
    gt: FloatArray,
    wins: list[Window],
    fixes: dict[int, tuple[FloatArray, FloatArray]],
    covs: list[FloatArray] | None = None,
    gt_sigma: FloatArray = GT_SIGMA,
) -> tuple[FloatArray, FloatArray]:
    """Ground-truth errors (heading wrapped) and covariances ``P + S_gt`` at the unfixed keyframes.

    ``gt`` shape (N + 1, 3) holds the ground truth at every sample of the log.
    """
    graph, values = build_graph(fixes, wins, covs)
    samples = [0] + [w.b for w in wins]
    keys = [i for i in range(len(samples)) if i not in fixes]
    poses, cw = _solve(graph, values, keys)
    e = gt[[samples[k] for k in keys]] - poses
    e[:, 2] = wrap_angle(e[:, 2])
    return e, cw + ground_truth_cov(gt_sigma)


def _result(
    model: str, scored: list[tuple[FloatArray, FloatArray]], gaps: int, params: dict[str, float]
) -> GraphResult:
    per_run = [nees(e, c) for e, c in scored]
    v = np.concatenate(per_run)
    e = np.concatenate([x[0] for x in scored])
    c = np.concatenate([x[1] for x in scored])
    return GraphResult(
        model,
        float(v.mean()),
        float(np.mean(v <= CHI2_3DOF_95)),
        int(v.size),
        gaps,
        np.array([x.mean() for x in per_run]),
        np.mean(e**2 / np.diagonal(c, axis1=1, axis2=2), axis=0),
        params,
    )


def measure(
    keyframe_every: float = 1.0,
    fix_every: float = 10.0,
    sigma: tuple[float, float, float] = (0.01, 0.01, 0.02),
    seed: int = 14,
    kind: str = "circular",
    noise: WheelNoise | None = None,
    study: RealRobotStudy | None = None,
) -> list[GraphResult]:
    """NEES at the keyframes of odokit's graph and of the tuned constant one (module doc).

    ``noise`` replaces the noise constants fitted on the squares (``run_study().noise``);
    ``study``: :func:`~odokit.studies.real_robot.run_study`'s result if the caller has it.
    """
    import_gtsam()
    study = run_study() if study is None else study
    robot = study.trajectory.robot
    noise = study.noise.model if noise is None else noise
    runs = [r for d in bundled_set_dirs(kind) for r in read_set(d).runs]
    every = max(1, round(keyframe_every / SAMPLE_PERIOD))
    fix_k = max(1, round(fix_every / keyframe_every))
    rw = []
    for r in runs:
        dl, dr = r.wheel_distances(robot)
        rw.append((r, windows(dl, dr, r.t, robot, noise, every)))
    rng = np.random.default_rng(seed)
    sg = np.asarray(sigma, dtype=float)
    fixes = [_fixes(r, w, fix_k, sg, rng) for r, w in rw]
    gaps = sum(math.ceil(len(w) / fix_k) for _, w in rw)
    ours = [score(r.gt, w, f) for (r, w), f in zip(rw, fixes, strict=True)]
    qp, qt = fit_constant(rw)
    const = [
        score(r.gt, w, f, [np.diag([qp, qp, qt]) * x.dt + FLOOR for x in w])
        for (r, w), f in zip(rw, fixes, strict=True)
    ]
    return [
        _result("odokit", ours, gaps, {"k_left": noise.k_left, "k_right": noise.k_right}),
        _result("constant diagonal", const, gaps, {"q_xy_per_s": qp, "q_theta_per_s": qt}),
    ]

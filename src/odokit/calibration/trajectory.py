"""Trajectory calibration: wheel diameters and wheel base from whole runs with ground truth.

Beyond UMBmark's end points, every run is cut into windows of ``window`` samples. Each
window starts from the ground-truth pose, is dead-reckoned with the candidate parameters
and compared with the ground truth at its end; the residuals of non-overlapping windows are
independent, and each is weighted by its covariance under the wheel-noise model
(:func:`odokit.dead_reckon`, constants ``k``) plus the ground truth's own noise at both
ends. The weighted least-squares estimate (the maximum-likelihood one for Gaussian
errors) is found by Gauss-Newton with a truncated pseudo-inverse: directions of the
parameter space the data do not determine are reported and left at their nominal values
instead of being filled with noise. End points of closed loops alone (``window=None``,
one residual per run) carry no scale: a uniform scale of both diameters and the wheel base
leaves them unchanged, and the diagnostics say so.

Parameters are ``(left_diameter, right_diameter, wheel_base)``; their covariance is
``(J^T J)^+`` of the whitened problem, also scaled by the reduced chi-square.

That covariance treats the windows as independent, but adjacent windows of a run share a
ground-truth sample: the one's end is the next one's start, so its noise ``n`` enters the
first residual as ``+n`` and the next as ``-T n`` (``T`` the start pose's lever,
``_whiteners``), ``Cov(r_k, r_k+1) = -N T_k+1^T``. Along a run the shared noise cancels
(the distance driven telescopes), so the independent-window covariance overstates what
the runs say about the scales: on synthetic truth (1 mm ground truth, windows of 0.4 m)
by 1.3-1.6 times in standard deviation. ``cov_sandwich`` is the estimator's covariance
with those cross terms, ``A (J^T C J) A`` with ``A = (J^T J)^+`` and ``C`` the whitened
residuals' block-tridiagonal covariance (the same chi-square scaling); it is what the
between-set estimate uses (:mod:`odokit.calibration.between_sets`). ``cov`` is kept as it
was (conservative) for what prints and decides identifiability.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from odokit.calibration.curvature import corrected_distances
from odokit.calibration.runs import (
    GROUND_TRUTH_SIGMA,
    RunWithTruth,
    as_gt_sigma,
    check_robot,
    check_runs,
    wheel_distances,
)
from odokit.core.checks import FloatArray, as_nonnegative_scalar, as_positive_scalar
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.kelly import transition_matrix
from odokit.core.kinematics import integrate_unchecked
from odokit.core.relative import rotate_covariance
from odokit.core.robot import DiffDrive
from odokit.core.stats import ground_truth_cov
from odokit.errors import OdokitInputError

__all__ = [
    "GEOMETRY_PARAMETERS",
    "TrajectoryCalibration",
    "calibrate_trajectory",
    "window_residuals",
]

GEOMETRY_PARAMETERS = ("left_diameter", "right_diameter", "wheel_base")
# Gauss-Newton stops at a step below this (relative parameters): 1e-5 of the smallest
# standard deviation met on real runs (~1e-4), and near what the finite-difference Jacobian
# (step 1e-7) resolves; 1e-12 was never reached, so every fit ran all its iterations
STEP_TOLERANCE = 1e-9


@dataclass(frozen=True)
class TrajectoryCalibration:
    """Result of :func:`calibrate_trajectory`."""

    robot: DiffDrive
    cov: FloatArray  # (3, 3), scaled by the reduced chi-square when it exceeds 1
    cov_unscaled: FloatArray
    chi2: float
    dof: int
    singular_values: FloatArray  # relative, of the whitened Jacobian in relative parameters
    undetermined: tuple[dict[str, float], ...]  # directions the data do not determine
    windows: int
    cov_sandwich: FloatArray | None = None  # (3, 3), shared GT samples included (docstring)
    curvature: tuple[float, float] | None = None  # (beta, its sd) when fitted (curvature=True)

    @property
    def determined(self) -> dict[str, bool]:
        """Whether each parameter is determined by the data on its own."""
        out = dict.fromkeys(GEOMETRY_PARAMETERS, True)
        for d in self.undetermined:
            for k, v in d.items():
                if abs(v) > 0.1:
                    out[k] = False
        return out

    def as_dict(self) -> dict[str, object]:
        std = np.sqrt(np.diag(self.cov))
        return {
            "wheel_base": self.robot.wheel_base,
            "left_diameter": self.robot.left_diameter,
            "right_diameter": self.robot.right_diameter,
            "std": dict(zip(GEOMETRY_PARAMETERS, std.tolist(), strict=True)),
            "cov": self.cov.tolist(),
            "chi2": self.chi2,
            "dof": self.dof,
            "reduced_chi2": self.chi2 / max(self.dof, 1),
            "singular_values": self.singular_values.tolist(),
            "determined": self.determined,
            "undetermined_directions": list(self.undetermined),
            "windows": self.windows,
            **({} if self.curvature is None else {"curvature_beta": list(self.curvature)}),
        }


_ORIGIN = np.zeros(3)


@dataclass(frozen=True)
class _Window:
    run: int
    a: int
    b: int


def _windows(runs: Sequence[RunWithTruth], window: int | None) -> list[_Window]:
    out = []
    for i, r in enumerate(runs):
        n = r.ticks_left.shape[0]
        w = n if window is None else window
        out += [_Window(i, a, min(a + w, n)) for a in range(0, n, w) if min(a + w, n) > a]
    return out


def _by_run(
    runs: Sequence[RunWithTruth], windows: list[_Window]
) -> Iterator[tuple[RunWithTruth, np.ndarray, np.ndarray, np.ndarray]]:
    """Each run that has windows: the run, its windows' rows in ``windows``, their first
    and last samples (sample indices)."""
    idx = np.array([(w.run, w.a, w.b) for w in windows], dtype=np.intp).reshape(-1, 3)
    for i, r in enumerate(runs):
        sel = np.flatnonzero(idx[:, 0] == i)
        if sel.size:
            yield r, sel, idx[sel, 1], idx[sel, 2]


def window_residuals(
    runs: Sequence[RunWithTruth], robot: DiffDrive, windows: list[_Window], beta: float = 0.0
) -> FloatArray:
    """Ground truth minus odometry at each window's end, started from the ground truth
    (``beta``: the curvature-dependent wheel base of :mod:`odokit.calibration.curvature`)."""
    runs = check_runs(runs)
    check_robot(robot)
    return _residuals(runs, robot, windows, beta)


def _residuals(
    runs: Sequence[RunWithTruth], robot: DiffDrive, windows: list[_Window], beta: float = 0.0
) -> FloatArray:
    """:func:`window_residuals` of checked runs, all windows of a run at once (the fit
    evaluates them thousands of times: one window at a time, in Python, was most of
    ``calibrate robot``)."""
    out = np.empty((len(windows), 3))
    for r, sel, a, b in _by_run(runs, windows):
        dl, dr = wheel_distances(r, robot)
        if beta:
            dl, dr = corrected_distances(dl, dr, beta)
        p, g = integrate_unchecked(dl, dr, robot.wheel_base, _ORIGIN), r.gt  # runs checked
        d = p[b, :2] - p[a, :2]
        rot = g[a, 2] - p[a, 2]
        c, s = np.cos(rot), np.sin(rot)
        out[sel, 0] = g[b, 0] - (g[a, 0] + c * d[:, 0] - s * d[:, 1])
        out[sel, 1] = g[b, 1] - (g[a, 1] + s * d[:, 0] + c * d[:, 1])
        out[sel, 2] = g[b, 2] - (g[a, 2] + p[b, 2] - p[a, 2])
    return out


def _window_covs(
    runs: Sequence[RunWithTruth], robot: DiffDrive, windows: list[_Window], k: tuple[float, float]
) -> tuple[FloatArray, FloatArray]:
    """Each window's odometry covariance, world frame, started at its ground-truth heading
    with ``cov0 = 0`` (n, 3, 3), and its displacement (n, 2): one dead reckoning per run,
    ``P_b - T P_a T^T`` (``T = T(p_b - p_a)``, Kelly's transition of the window: the
    covariance the window adds, exact for first-order propagation, where the transitions
    compose) turned by the ground truth's heading minus the odometry's at the start."""
    covs = np.empty((len(windows), 3, 3))
    disp = np.empty((len(windows), 2))
    for r, sel, a, b in _by_run(runs, windows):
        dl, dr = wheel_distances(r, robot)
        res = dead_reckon(dl, dr, robot.wheel_base, k[0], k[1], engine="numpy")
        p, c = res.poses, res.covs
        t = transition_matrix(p[b], p[a])
        inside = c[b] - t @ c[a] @ np.swapaxes(t, 1, 2)
        turn = r.gt[a, 2] - p[a, 2]
        covs[sel] = rotate_covariance(0.5 * (inside + np.swapaxes(inside, 1, 2)), turn)
        d = p[b, :2] - p[a, :2]
        cs, sn = np.cos(turn), np.sin(turn)
        disp[sel, 0] = cs * d[:, 0] - sn * d[:, 1]
        disp[sel, 1] = sn * d[:, 0] + cs * d[:, 1]
    return covs, disp


def _whiteners(
    runs: Sequence[RunWithTruth],
    robot: DiffDrive,
    windows: list[_Window],
    k: tuple[float, float],
    gt_sigma: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Inverse Cholesky factors of each window's residual covariance, (n, 3, 3), and each
    window's lever ``T`` of its start pose's ground-truth noise, (n, 3, 3)."""
    gt = ground_truth_cov(gt_sigma)
    covs, d = _window_covs(runs, robot, windows, k)
    levers = transition_matrix(np.column_stack([d, np.zeros(len(windows))]), _ORIGIN)
    cov = covs + gt + levers @ gt @ np.swapaxes(levers, 1, 2)
    try:
        out: FloatArray = np.linalg.inv(np.linalg.cholesky(cov))
    except np.linalg.LinAlgError:
        raise OdokitInputError(
            f"Expected `k` and `gt_sigma` to give every window a positive definite "
            f"residual covariance, got a singular one (k = {k}, gt_sigma = "
            f"{gt_sigma.tolist()}): give some noise"
        ) from None
    return out, levers


def _sandwich(
    jac: FloatArray,
    cov_rel: FloatArray,
    windows: list[_Window],
    white: FloatArray,
    levers: FloatArray,
    gt: FloatArray,
) -> FloatArray:
    """``A (J^T C J) A`` (module docstring): the whitened Jacobian ``jac`` (3 n, 3), ``A =
    cov_rel``, ``C`` identity blocks plus the shared-sample blocks of adjacent windows."""
    j = jac.reshape(len(windows), 3, -1)
    meat = jac.T @ jac
    for k in range(len(windows) - 1):
        a, b = windows[k], windows[k + 1]
        if a.run != b.run or a.b != b.a:
            continue
        cross = white[k] @ (-gt @ levers[k + 1].T) @ white[k + 1].T
        m = j[k].T @ cross @ j[k + 1]
        meat += m + m.T
    out: FloatArray = cov_rel @ meat @ cov_rel
    return 0.5 * (out + out.T)


def _check_whole(value: object, name: str, allow_none: bool = False) -> None:
    if value is None and allow_none:
        return
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise OdokitInputError(f"Expected `{name}` to be a whole number >= 1, got {value!r}")


def _checked_options(
    window: int | None, iterations: int, k: tuple[float, float]
) -> tuple[float, float]:
    _check_whole(window, "window", allow_none=True)
    _check_whole(iterations, "iterations")
    if not isinstance(k, tuple | list) or len(k) != 2:
        raise OdokitInputError(f"Expected `k` to be (k_left, k_right), got {k!r}")
    return (as_nonnegative_scalar(k[0], "k[0]"), as_nonnegative_scalar(k[1], "k[1]"))


def calibrate_trajectory(
    runs: Sequence[RunWithTruth],
    robot: DiffDrive,
    *,
    window: int | None = 40,
    k: tuple[float, float] = (1e-3, 1e-3),
    gt_sigma: tuple[float, float, float] = GROUND_TRUTH_SIGMA,
    rcond: float = 1e-9,
    max_rel_std: float = 0.02,
    iterations: int = 20,
    curvature: bool = False,
) -> TrajectoryCalibration:
    """Weighted least squares of ``(left_diameter, right_diameter, wheel_base)``.

    Parameters
    ----------
    runs : runs with ground truth (any paths)
    robot : the nominal robot (start values, ticks per revolution)
    window : samples per window (default 40, 2 s at 20 Hz); ``None`` for whole runs
    k : wheel-noise constants for the weights, m^(1/2)
    gt_sigma : ground-truth noise (x, y in m, theta in rad)
    rcond : singular values below ``rcond`` times the largest count as undetermined
    max_rel_std : so does a direction whose standard deviation exceeds this fraction of
        the nominal parameters (2 %): the data barely constrain it
    curvature : also fit ``beta`` of :mod:`odokit.calibration.curvature` (a fourth
        parameter, absolute; ``curvature`` of the result), the covariances staying those
        of the geometry (its 3 x 3 block)
    """
    check_robot(robot)
    runs = check_runs(runs, robot=robot)
    if not runs:
        raise OdokitInputError("trajectory calibration needs runs with ground truth, got none")
    kk = _checked_options(window, iterations, k)
    sigma_gt = as_gt_sigma(gt_sigma)
    rcond = as_positive_scalar(rcond, "rcond")
    max_rel_std = as_positive_scalar(max_rel_std, "max_rel_std")
    wins = _windows(runs, window)
    white, levers = _whiteners(runs, robot, wins, kk, sigma_gt)
    nominal = np.array([robot.left_diameter, robot.right_diameter, robot.wheel_base])
    npar = 4 if curvature else 3

    def make(x: FloatArray) -> DiffDrive:
        p = nominal * (1.0 + x[:3])
        return robot.with_parameters(left_diameter=p[0], right_diameter=p[1], wheel_base=p[2])

    def resid(x: FloatArray) -> FloatArray:
        r = _residuals(runs, make(x), wins, float(x[3]) if curvature else 0.0)  # runs checked
        out: FloatArray = np.einsum("nij,nj->ni", white, r).ravel()
        return out

    x = np.zeros(npar)
    h = 1e-7
    for _ in range(iterations):
        r0 = resid(x)
        steps = np.eye(npar)
        jac = np.stack([(resid(x + h * e) - resid(x - h * e)) / (2 * h) for e in steps], axis=1)
        u, s, vt = np.linalg.svd(jac, full_matrices=False)
        sigma = np.sqrt(max(1.0, float(r0 @ r0) / max(r0.size - npar, 1)))
        keep = (s > rcond * s[0]) & (sigma / np.where(s > 0, s, np.inf) <= max_rel_std)
        step = -(vt[keep].T @ ((u[:, keep].T @ r0) / s[keep]))
        x = x + step
        if np.max(np.abs(step)) < STEP_TOLERANCE:
            break
    if not keep.any():  # s[0] == 0 too: no direction of the geometry moves any window
        raise OdokitInputError(
            "Expected `runs` to determine the geometry (left_diameter, right_diameter, "
            "wheel_base): no combination of them changes the runs' odometry measurably; "
            "record runs that drive and turn"
        )
    r = resid(x)
    chi2 = float(r @ r)
    dof = r.size - int(keep.sum())
    # covariance of relative parameters, then of the parameters themselves
    inv_s2 = np.where(keep, 1.0 / np.where(keep, s, 1.0) ** 2, 0.0)
    cov_rel = (vt.T * inv_s2) @ vt
    scale = max(1.0, chi2 / max(dof, 1))
    names = (*GEOMETRY_PARAMETERS, "beta")[:npar]
    undetermined = tuple(dict(zip(names, v.tolist(), strict=True)) for v in vt[~keep])
    sand = _sandwich(jac, cov_rel, wins, white, levers, ground_truth_cov(sigma_gt))
    units = np.outer(nominal, nominal)
    beta = (float(x[3]), float(np.sqrt(sand[3, 3] * scale))) if curvature else None
    return TrajectoryCalibration(
        make(x), cov_rel[:3, :3] * units * scale, cov_rel[:3, :3] * units, chi2, dof,
        s / s[0], undetermined, len(wins), sand[:3, :3] * units * scale, beta,
    )  # fmt: skip

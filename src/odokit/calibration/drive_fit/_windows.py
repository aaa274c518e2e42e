"""Windows of a run: the odometry's relative poses, their sensitivities to the parameters,
their covariance under each noise term, and the ground truth's (derivations 1-4 of
:mod:`odokit.calibration.drive_fit`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odokit.calibration.drive_fit._terms import NoiseTerms
from odokit.calibration.drive_fit.run import DriveRun
from odokit.core.checks import FloatArray
from odokit.core.drives.base import Drive, DriveNoise, integrate_motion
from odokit.core.drives.propagation import parameter_sensitivity, propagate
from odokit.core.relative import relative_pose
from odokit.core.stats import wrap_angle

__all__ = [
    "DEFAULT_CHUNK",
    "RunUnits",
    "block_diagonal",
    "chunk_parts",
    "relative_motion",
    "run_units",
    "term_window_covs",
    "truth_residuals",
    "truth_window_cov",
    "unit_window_covs",
    "window_bounds",
    "window_chunks",
    "with_neighbours",
]


def window_bounds(run: DriveRun, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Window boundaries (sample indices) and their positions in ``run.at``: consecutive
    truth poses at least ``window`` samples apart (derivation 1); a short tail joins the
    last window."""
    keep = [0]
    while True:  # the first truth pose at least `window` after the last kept (at increases)
        j = int(np.searchsorted(run.at, run.at[keep[-1]] + window, side="left"))
        if j >= run.at.size:
            break
        keep.append(j)
    if keep[-1] != run.at.size - 1:
        if len(keep) > 1:
            keep[-1] = run.at.size - 1
        else:
            keep.append(run.at.size - 1)
    idx = np.array(keep)
    return run.at[idx], idx


DEFAULT_CHUNK = 8  # windows per chunk; one window left out between chunks (derivation 4)


def window_chunks(windows: int, chunk: int) -> list[tuple[int, int]]:
    """Ranges ``[a, b)`` of windows: ``chunk`` consecutive windows, then one left out, so
    that no two chunks share a ground-truth pose (derivation 4)."""
    out, a = [], 0
    while a < windows:
        b = min(a + chunk, windows)
        out.append((a, b))
        a = b + 1
    return out


def block_diagonal(units: FloatArray) -> FloatArray:
    """(J, W, 3, 3) window covariances as block-diagonal matrices (J, 3W, 3W)."""
    j, w = units.shape[:2]
    out = np.zeros((j, w, 3, w, 3))
    ar = np.arange(w)
    out[:, ar, :, ar, :] = np.swapaxes(units, 0, 1)
    return out.reshape(j, 3 * w, 3 * w)


def with_neighbours(dense: FloatArray, cross: FloatArray) -> FloatArray:
    """``dense`` (J, 3W, 3W) with the covariances of each window with the next, ``cross``
    (J, W - 1, 3, 3), in its off-diagonal blocks (eq. 3b)."""
    out = dense.copy()
    for k in range(cross.shape[1]):
        out[:, 3 * k : 3 * k + 3, 3 * k + 3 : 3 * k + 6] = cross[:, k]
        out[:, 3 * k + 3 : 3 * k + 6, 3 * k : 3 * k + 3] = np.swapaxes(cross[:, k], 1, 2)
    return out


def chunk_parts(
    run: DriveRun,
    idx: np.ndarray,
    units: FloatArray,
    chunk: int,
    cross: FloatArray | None = None,
) -> list[tuple[int, int, FloatArray, FloatArray]]:
    """``(a, b, units (J, m, m), truth (m, m))`` of each chunk of the run's windows;
    ``cross`` (J, W - 1, 3, 3) the windows' covariances with the next (eq. 3b), if any."""
    out = []
    for a, b in window_chunks(idx.size - 1, chunk):
        dense = block_diagonal(units[:, a:b])
        if cross is not None:
            dense = with_neighbours(dense, cross[:, a : b - 1])
        out.append((a, b, dense, truth_window_cov(run, idx[a : b + 1])))
    return out


def _start_frame(theta: FloatArray) -> FloatArray:
    """``A = diag(R(theta)^T, 1)``, shape (..., 3, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    out = np.zeros((*np.shape(theta), 3, 3))
    out[..., 0, 0], out[..., 0, 1] = c, s
    out[..., 1, 0], out[..., 1, 1] = -s, c
    out[..., 2, 2] = 1.0
    return out


def _transition(start: FloatArray, end: FloatArray) -> FloatArray:
    """Kelly's ``T(p_b - p_a)``, shape (W, 3, 3)."""
    out = np.broadcast_to(np.eye(3), (start.shape[0], 3, 3)).copy()
    out[:, 0, 2] = -(end[:, 1] - start[:, 1])
    out[:, 1, 2] = end[:, 0] - start[:, 0]
    return out


def relative_motion(
    drive: Drive, readings: FloatArray, dt: FloatArray | None, bounds: np.ndarray
) -> tuple[FloatArray, FloatArray]:
    """The odometry's relative pose over each window (frame of its start), (W, 3), and its
    sensitivity to the parameters ``A_a (S_b - T(p_b - p_a) S_a)`` (eq. 2), (W, 3, P)."""
    poses = integrate_motion(drive.motion(readings, dt))
    a, b = bounds[:-1], bounds[1:]
    rel = relative_pose(poses[a], poses[b])
    sens = parameter_sensitivity(drive, readings, dt)
    jac = _start_frame(poses[a, 2]) @ (sens[b] - _transition(poses[a], poses[b]) @ sens[a])
    return rel, jac


def unit_window_covs(
    drive: Drive,
    readings: FloatArray,
    dt: FloatArray | None,
    bounds: np.ndarray,
    units: Sequence[DriveNoise],
) -> tuple[FloatArray, FloatArray | None]:
    """Covariance of each window's relative pose under each unit noise term,
    ``A_a (P_b - T P_a T^T) A_a^T`` (eq. 3), shape (J, W, 3, 3); with a noise whose reading
    errors correlate neighbouring windows, ``P`` without them and their windows' own
    covariances added, and their covariances with the next window, (J, W - 1, 3, 3)
    (eq. 3b; None when no term has any)."""
    a, b = bounds[:-1], bounds[1:]
    out = np.empty((len(units), a.size, 3, 3))
    cross = None
    for j, unit in enumerate(units):
        res = propagate(drive, readings, unit, dt)
        covs = res.covs
        win = unit.correlated_window_cov(drive, readings, dt, res.poses, bounds)
        if win is not None:  # eq. 3b: the correlated part over the windows, not P's
            corr = unit.correlated_cov(drive, readings, dt, res.poses)
            covs = covs if corr is None else covs - corr
        t = _transition(res.poses[a], res.poses[b])
        frame = _start_frame(res.poses[a, 2])
        inside = covs[b] - t @ covs[a] @ np.swapaxes(t, 1, 2)
        c = frame @ inside @ np.swapaxes(frame, 1, 2)
        out[j] = 0.5 * (c + np.swapaxes(c, 1, 2))
        if win is not None:
            out[j] += win[0]  # (3b)
            cross = np.zeros((len(units), a.size - 1, 3, 3)) if cross is None else cross
            cross[j] = win[1]
    return out, cross


def term_window_covs(
    drive: Drive, readings: FloatArray, dt: FloatArray | None, bounds: np.ndarray, terms: NoiseTerms
) -> tuple[FloatArray, FloatArray | None]:
    """The windows' covariance per unit variance of each term (eq. 5), (J, W, 3, 3), and
    with the next window (J, W - 1, 3, 3) or None (eq. 3b)."""
    n = len(terms.names)
    probes = [terms.probe(j) for j in range(n)]
    units, cross = unit_window_covs(
        drive, readings, dt, bounds, [terms.alone(j, probes[j]) for j in range(n)]
    )
    scale = np.array([probes[j] ** terms.power[j] for j in range(n)])[:, None, None, None]
    out: FloatArray = units / scale
    return out, None if cross is None else cross / scale


# bounds, their truth rows, unit covariances, those with the next window (or None)
RunUnits = tuple[np.ndarray, np.ndarray, FloatArray, FloatArray | None]


def run_units(
    drive: Drive, runs: Sequence[DriveRun], terms: NoiseTerms, window: int
) -> list[RunUnits]:
    """Each run's window bounds, their rows in ``truth``, unit covariances (J, W, 3, 3)
    and those with the next window (J, W - 1, 3, 3) or None (eq. 3b)."""
    out = []
    for run in runs:
        bounds, idx = window_bounds(run, window)
        units, cross = term_window_covs(drive, run.readings, run.dt, bounds, terms)
        out.append((bounds, idx, units, cross))
    return out


def truth_residuals(run: DriveRun, idx: np.ndarray, rel: FloatArray) -> FloatArray:
    """Ground truth minus odometry, relative poses of the windows (eq. 1), heading wrapped,
    shape (W, 3)."""
    g = run.truth[idx]
    out = relative_pose(g[:-1], g[1:]) - rel
    out[:, 2] = wrap_angle(out[:, 2])
    return out


def truth_window_cov(run: DriveRun, idx: np.ndarray) -> FloatArray:
    """Covariance of the windows' ground-truth relative poses, (3W, 3W) (eq. 4): each
    boundary's error enters the window it ends and the one it starts."""
    g = run.truth[idx]
    w = idx.size - 1
    rel = relative_pose(g[:-1], g[1:])
    j_end = _start_frame(g[:-1, 2])
    j_start = -j_end
    j_start[:, 0, 2] = rel[:, 1]
    j_start[:, 1, 2] = -rel[:, 0]
    big = np.zeros((3 * w, 3 * (w + 1)))
    for k in range(w):
        big[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = j_start[k]
        big[3 * k : 3 * k + 3, 3 * k + 3 : 3 * k + 6] = j_end[k]
    n = run.truth_cov[idx]
    nb = np.zeros((3 * (w + 1), 3 * (w + 1)))
    for k in range(w + 1):
        nb[3 * k : 3 * k + 3, 3 * k : 3 * k + 3] = n[k]
    out: FloatArray = big @ nb @ big.T
    return 0.5 * (out + out.T)

"""Windows of a run: the odometry's relative poses, their sensitivities to the parameters,
their covariance under each noise term, and the ground truth's (derivations 1-4 of
:mod:`odokit.calibration.drive_fit`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from odokit.calibration.drive_fit._terms import NoiseTerms
from odokit.calibration.drive_fit.run import DriveRun
from odokit.core.checks import FloatArray
from odokit.core.drives.base import (
    Drive,
    DriveNoise,
    integrate_motion,
    step_jacobian,
    step_jacobian_entries,
)
from odokit.core.drives.propagation import motion_covariance, propagate
from odokit.core.kelly import transition_matrix
from odokit.core.relative import relative_pose
from odokit.core.stats import wrap_angle

__all__ = [
    "DEFAULT_CHUNK",
    "RunUnits",
    "block_diagonal",
    "chunk_parts",
    "relative_motion",
    "relative_poses",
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


def relative_motion(
    drive: Drive, readings: FloatArray, dt: FloatArray | None, bounds: np.ndarray
) -> tuple[FloatArray, FloatArray]:
    """The odometry's relative pose over each window (frame of its start), (W, 3), and its
    sensitivity to the parameters ``A_a (S_b - T(p_b - p_a) S_a)`` (eq. 2), (W, 3, P).

    ``S_b - T(p_b - p_a) S_a = sum_{a<i<=b} T(p_b - p_i) A_i`` (eq. P3 of
    :mod:`odokit.core.drives.propagation`, ``A_i = L_i N_i``): the heading row is the sum
    of ``A_i[theta]``, the position rows the sums of ``A_i[xy] + J2 (p_b - p_i)
    A_i[theta]``, from running sums over the run (the motions and poses computed once)."""
    u = drive.motion(readings, dt)
    poses = integrate_motion(u)
    a, b = bounds[:-1], bounds[1:]
    rel = relative_pose(poses[a], poses[b])
    steps = step_jacobian(poses[:-1, 2], u) @ drive.parameter_jacobian(readings, dt)  # A_i
    x, y = poses[1:, 0:1], poses[1:, 1:2]
    run = np.zeros((3, poses.shape[0], steps.shape[2]))
    np.cumsum(steps[:, 2], axis=0, out=run[0, 1:])  # sum A_i[theta]
    np.cumsum(steps[:, 0] + y * steps[:, 2], axis=0, out=run[1, 1:])  # + y_i A_i[theta]
    np.cumsum(steps[:, 1] - x * steps[:, 2], axis=0, out=run[2, 1:])  # - x_i A_i[theta]
    d = run[:, b] - run[:, a]  # (3, W, P): the window's sums
    inside = np.stack(
        [d[1] - poses[b, 1:2] * d[0], d[2] + poses[b, 0:1] * d[0], d[0]], axis=1
    )  # (P3) over the window
    jac = _start_frame(poses[a, 2]) @ inside
    return rel, jac


def relative_poses(
    drive: Drive, readings: FloatArray, dt: FloatArray | None, bounds: np.ndarray
) -> FloatArray:
    """The odometry's relative pose over each window, (W, 3): :func:`relative_motion`'s
    first result, without the sensitivities."""
    poses = integrate_motion(drive.motion(readings, dt))
    out: FloatArray = relative_pose(poses[bounds[:-1]], poses[bounds[1:]])
    return out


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
    (eq. 3b; None when no term has any). The terms without correlated errors are summed
    over their windows directly, all at once (:func:`_white_window_covs`)."""
    a, b = bounds[:-1], bounds[1:]
    out = np.empty((len(units), a.size, 3, 3))
    cross = None
    u = drive.motion(readings, dt)
    poses = integrate_motion(u)
    white = [
        j
        for j, unit in enumerate(units)
        if unit.correlated_cov(drive, readings, dt, poses) is None
        and unit.correlated_window_cov(drive, readings, dt, poses, bounds) is None
    ]
    if white:
        out[white] = _white_window_covs(drive, readings, dt, poses, u, bounds, units, white)
    for j in sorted(set(range(len(units))) - set(white)):
        unit = units[j]
        res = propagate(drive, readings, unit, dt)
        covs = res.covs
        win = unit.correlated_window_cov(drive, readings, dt, res.poses, bounds)
        if win is not None:  # eq. 3b: the correlated part over the windows, not P's
            corr = unit.correlated_cov(drive, readings, dt, res.poses)
            covs = covs if corr is None else covs - corr
        t = transition_matrix(res.poses[b], res.poses[a])  # Kelly's T(p_b - p_a)
        frame = _start_frame(res.poses[a, 2])
        inside = covs[b] - t @ covs[a] @ np.swapaxes(t, 1, 2)
        c = frame @ inside @ np.swapaxes(frame, 1, 2)
        out[j] = 0.5 * (c + np.swapaxes(c, 1, 2))
        if win is not None:
            out[j] += win[0]  # (3b)
            cross = np.zeros((len(units), a.size - 1, 3, 3)) if cross is None else cross
            cross[j] = win[1]
    return out, cross


def _dot(pairs: Sequence[tuple[FloatArray | None, FloatArray]]) -> FloatArray:
    """``sum a * b`` over the pairs whose ``a`` is not a structural zero (None)."""
    out = np.zeros_like(pairs[0][1])
    for a, b in pairs:
        if a is not None:
            out = out + a * b
    return out


def _white_window_covs(
    drive: Drive,
    readings: FloatArray,
    dt: FloatArray | None,
    poses: FloatArray,
    u: FloatArray,
    bounds: np.ndarray,
    units: Sequence[DriveNoise],
    which: Sequence[int],
) -> FloatArray:
    """Eq. 3 of the terms ``which``, (len(which), W, 3, 3): ``P_b - T P_a T^T = sum_{a<i<=b}
    T(p_b - p_i) U_i T(p_b - p_i)^T`` (eq. P2 over the window), ``U_i = L_i M_i L_i^T``
    (P1, B2). With ``T(p_b - p_i) = [[I, g_b - g_i], [0, 1]]``, ``g = (-y, x)``, and ``U``
    in blocks ``[[Q, q], [q^T, s]]``, each window's sum is ``[[Q', q'], [q'^T, s']]``:
    ``s' = sum s``, ``q' = sum q + g_b sum s - sum s g``, ``Q' = sum Q + (g_b sum q^T -
    sum g q^T) + (...)^T + g_b g_b^T sum s - g_b (sum s g)^T - (sum s g) g_b^T + sum s g
    g^T``: running sums over the run, differenced at the window's ends. Entry by entry,
    each a (J, N) array, as :func:`odokit.core.drives.propagate` computes (P1)."""
    lever = step_jacobian_entries(poses[:-1, 2], u)  # L_i (B2)
    m = np.stack([motion_covariance(drive, units[j], readings, dt) for j in which])  # (P1)
    body = [[np.ascontiguousarray(m[..., i, k]) for k in range(3)] for i in range(3)]
    half = [
        [_dot([(lever[i][k], body[k][c]) for k in range(3)]) for c in range(3)] for i in range(3)
    ]

    def world(i: int, j: int) -> FloatArray:  # (L M L^T)_ij
        return _dot([(lever[j][c], half[i][c]) for c in range(3)])

    g0, g1 = -poses[1:, 1], poses[1:, 0]  # g_i at the pose after sample i
    q0, q1, sv = world(0, 2), world(1, 2), world(2, 2)
    chans = [
        world(0, 0),
        world(0, 1),
        world(1, 1),
        q0,
        q1,
        sv,
        g0 * q0,
        g0 * q1,
        g1 * q0,
        g1 * q1,
        sv * g0,
        sv * g1,
        sv * g0 * g0,
        sv * g0 * g1,
        sv * g1 * g1,
    ]
    run = np.zeros((len(chans), len(which), poses.shape[0]))
    np.cumsum(np.stack(chans), axis=-1, out=run[..., 1:])
    d = run[..., bounds[1:]] - run[..., bounds[:-1]]  # (15, J, W): the windows' sums
    b0, b1 = -poses[bounds[1:], 1], poses[bounds[1:], 0]  # g_b
    inside = np.empty((len(which), bounds.size - 1, 3, 3))
    for i, (gi, sq, sgi) in enumerate(((b0, d[3], d[10]), (b1, d[4], d[11]))):
        inside[..., i, 2] = inside[..., 2, i] = sq + gi * d[5] - sgi  # q'
    for i, j, k in ((0, 0, 0), (0, 1, 1), (1, 1, 2)):
        gi, gj = (b0, b1)[i], (b0, b1)[j]
        lin = gi * d[3 + j] - d[6 + 2 * i + j] + gj * d[3 + i] - d[6 + 2 * j + i]
        ss = gi * gj * d[5] - gi * d[10 + j] - gj * d[10 + i] + d[12 + i + j]
        inside[..., i, j] = inside[..., j, i] = d[k] + lin + ss  # Q'
    inside[..., 2, 2] = d[5]  # s'
    frame = _start_frame(poses[bounds[:-1], 2])
    c = frame @ inside @ np.swapaxes(frame, -1, -2)
    out: FloatArray = 0.5 * (c + np.swapaxes(c, -1, -2))
    return out


def term_window_covs(
    drive: Drive,
    readings: FloatArray,
    dt: FloatArray | None,
    bounds: np.ndarray,
    terms: NoiseTerms,
    skip: np.ndarray | None = None,
) -> tuple[FloatArray, FloatArray | None]:
    """The windows' covariance per unit variance of each term (eq. 5), (J, W, 3, 3), and
    with the next window (J, W - 1, 3, 3) or None (eq. 3b); 0 for the terms ``skip``
    (held at a variance of 0, where they add nothing)."""
    n = len(terms.names)
    todo = [j for j in range(n) if skip is None or not skip[j]]
    probes = [terms.probe(j) for j in todo]
    got, got_cross = unit_window_covs(
        drive, readings, dt, bounds, [terms.alone(j, p) for j, p in zip(todo, probes, strict=True)]
    )
    scale = np.array([p ** terms.power[j] for j, p in zip(todo, probes, strict=True)])
    units = np.zeros((n, bounds.size - 1, 3, 3))
    units[todo] = got / scale[:, None, None, None]
    if got_cross is None:
        return units, None
    cross = np.zeros((n, bounds.size - 2, 3, 3))
    cross[todo] = got_cross / scale[:, None, None, None]
    return units, cross


# bounds, their truth rows, unit covariances, those with the next window (or None)
RunUnits = tuple[np.ndarray, np.ndarray, FloatArray, FloatArray | None]


def run_units(
    drive: Drive,
    runs: Sequence[DriveRun],
    terms: NoiseTerms,
    window: int,
    skip: np.ndarray | None = None,
) -> list[RunUnits]:
    """Each run's window bounds, their rows in ``truth``, unit covariances (J, W, 3, 3)
    and those with the next window (J, W - 1, 3, 3) or None (eq. 3b); 0 for the terms
    ``skip`` (:func:`term_window_covs`)."""
    out = []
    for run in runs:
        bounds, idx = window_bounds(run, window)
        units, cross = term_window_covs(drive, run.readings, run.dt, bounds, terms, skip)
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
    ar = np.arange(w)
    big = np.zeros((w, 3, w + 1, 3))
    big[ar, :, ar, :] = j_start
    big[ar, :, ar + 1, :] = j_end
    nb = np.zeros((w + 1, 3, w + 1, 3))
    nb[np.arange(w + 1), :, np.arange(w + 1), :] = run.truth_cov[idx]
    flat = big.reshape(3 * w, 3 * (w + 1))
    out: FloatArray = flat @ nb.reshape(3 * (w + 1), 3 * (w + 1)) @ flat.T
    return 0.5 * (out + out.T)

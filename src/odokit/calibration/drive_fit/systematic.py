"""Any drive's systematic parameters by weighted least squares of the windows' relative
poses (derivations 1-4 and 9 of :mod:`odokit.calibration.drive_fit`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import cholesky, solve_triangular

from odokit.calibration.drive_fit._terms import noise_terms
from odokit.calibration.drive_fit._windows import (
    DEFAULT_CHUNK,
    RunUnits,
    chunk_parts,
    relative_motion,
    run_units,
    truth_residuals,
)
from odokit.calibration.drive_fit.run import DriveRun, check_drive_runs
from odokit.core.checks import FloatArray
from odokit.core.drives.base import Drive, DriveNoise
from odokit.errors import OdokitInputError

__all__ = ["DEFAULT_WINDOW", "Z95", "DriveSystematicFit", "check_window", "fit_drive_systematic"]

DEFAULT_WINDOW = 25  # samples per window: 0.5 s at 50 Hz
Z95 = 1.959963984540054
RCOND = 1e-9  # singular values (column-scaled) below this of the largest: not determined
STEP_TOLERANCE = 1e-6  # Gauss-Newton stops at a step below this many standard deviations


@dataclass(frozen=True)
class DriveSystematicFit:
    """Result of :func:`fit_drive_systematic`.

    ``cov`` (P, P) the parameters' covariance ``(J^T V^-1 J)^+`` (eq. 9), times ``scale``;
    ``intervals`` the 95 % Wald intervals by parameter; ``undetermined`` the directions of
    the parameter space the runs do not reach (column-scaled, unit length), each a dict by
    parameter; ``singular_values`` relative, of the whitened, column-scaled Jacobian."""

    drive: Drive
    cov: FloatArray
    intervals: dict[str, tuple[float, float]]
    chi2: float
    dof: int
    windows: int
    singular_values: FloatArray
    undetermined: tuple[dict[str, float], ...]
    scale: float = 1.0

    @property
    def std(self) -> dict[str, float]:
        sd = np.sqrt(np.maximum(np.diag(self.cov), 0.0))
        return dict(zip(self.drive.parameters, sd.tolist(), strict=True))


def check_window(window: object, name: str = "window") -> int:
    if isinstance(window, bool) or not isinstance(window, int | np.integer) or window < 1:
        raise OdokitInputError(f"Expected `{name}` to be a whole number >= 1, got {window!r}")
    return int(window)


# a run's window bounds, their rows in ``truth``, and the inverse Cholesky factors of its
# chunks as one map (n, 3W) of its windows' residuals to whitened ones
Whitener = tuple[np.ndarray, np.ndarray, FloatArray]


def whiteners(
    runs: Sequence[DriveRun], parts: Sequence[RunUnits], v: FloatArray, chunk: int
) -> list[Whitener]:
    """Per run, ``L^-1`` of each chunk of windows, ``L`` the lower Cholesky factor of its
    covariance ``V`` under the noise of variances ``v`` plus the ground truth's (eqs.
    3-5), placed on the chunk's residuals (the windows left out between chunks: none)."""
    out = []
    for i, (run, (bounds, idx, units, cross)) in enumerate(zip(runs, parts, strict=True)):
        rows = []
        for a, b, dense, truth in chunk_parts(run, idx, units, chunk, cross):
            try:
                chol = cholesky(truth + np.einsum("j,jab->ab", v, dense), lower=True)
            except np.linalg.LinAlgError:
                raise OdokitInputError(
                    f"Expected `noise` and the runs' `truth_cov` to give every window of run "
                    f"{i} a positive definite covariance, got a singular one: give some noise"
                ) from None
            inv = solve_triangular(chol, np.eye(chol.shape[0]), lower=True, check_finite=False)
            row = np.zeros((inv.shape[0], 3 * (idx.size - 1)))
            row[:, 3 * a : 3 * b] = inv
            rows.append(row)
        out.append((bounds, idx, np.vstack(rows)))
    return out


def _whitened(
    drive: Drive, runs: Sequence[DriveRun], white: Sequence[Whitener]
) -> tuple[FloatArray, FloatArray]:
    """Whitened residuals (n,) and their Jacobian ``d r / d p`` (n, P), all chunks stacked."""
    rs, js = [], []
    for run, (bounds, idx, inv) in zip(runs, white, strict=True):
        rel, jac = relative_motion(drive, run.readings, run.dt, bounds)
        rs.append(inv @ truth_residuals(run, idx, rel).ravel())
        js.append(inv @ -jac.reshape(-1, jac.shape[-1]))
    return np.concatenate(rs), np.concatenate(js)


def gauss_newton(
    drive: Drive,
    runs: Sequence[DriveRun],
    white: Sequence[Whitener],
    iterations: int = 20,
) -> DriveSystematicFit:
    """Gauss-Newton on the whitened windows (eq. 9) with a truncated pseudo-inverse:
    directions the runs do not reach stay at their start values and are reported."""
    names = drive.parameters
    p = drive.parameter_values()
    for _ in range(iterations):
        r, jac = _whitened(drive, runs, white)
        col = np.linalg.norm(jac, axis=0)
        col = np.where(col > 0, col, 1.0)
        u, s, vt = np.linalg.svd(jac / col, full_matrices=False)
        keep = s > RCOND * s[0] if s[0] > 0 else np.zeros(s.size, bool)
        step = -(vt[keep].T @ ((u[:, keep].T @ r) / s[keep])) / col
        p = p + step
        drive = drive.with_parameters(**dict(zip(names, p.tolist(), strict=True)))
        sd = np.sqrt(np.sum((vt[keep].T / s[keep]) ** 2, axis=1)) / col
        if np.all(np.abs(step) <= STEP_TOLERANCE * np.where(sd > 0, sd, np.inf)):
            break
    r, jac = _whitened(drive, runs, white)
    col = np.linalg.norm(jac, axis=0)
    col = np.where(col > 0, col, 1.0)
    _, s, vt = np.linalg.svd(jac / col, full_matrices=False)
    keep = s > RCOND * s[0] if s[0] > 0 else np.zeros(s.size, bool)
    cov = ((vt[keep].T / s[keep] ** 2) @ vt[keep]) / np.outer(col, col)
    lost = vt[~keep]
    if s.size < len(names):  # fewer residuals than parameters
        lost = np.vstack([lost, np.linalg.svd(jac / col)[2][s.size :]])
    undetermined = tuple(dict(zip(names, v.tolist(), strict=True)) for v in lost)
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    intervals = {
        k: (v - Z95 * e, v + Z95 * e) if k not in _touched(undetermined) else (-math.inf, math.inf)
        for k, v, e in zip(names, p.tolist(), sd.tolist(), strict=True)
    }
    return DriveSystematicFit(
        drive,
        cov,
        intervals,
        float(r @ r),
        int(r.size - keep.sum()),
        int(r.size // 3),
        s / s[0] if s[0] > 0 else s,
        undetermined,
    )


def _touched(undetermined: Sequence[dict[str, float]], share: float = 0.1) -> set[str]:
    """The parameters with a component above ``share`` in an undetermined direction."""
    return {k for d in undetermined for k, v in d.items() if abs(v) > share}


def fit_drive_systematic(
    drive: Drive,
    runs: Sequence[DriveRun],
    noise: DriveNoise,
    *,
    window: int = DEFAULT_WINDOW,
    chunk: int = DEFAULT_CHUNK,
    iterations: int = 20,
    conservative: bool = False,
) -> DriveSystematicFit:
    """A drive's systematic parameters (``drive.parameters``) from runs with ground truth,
    the noise known.

    Each run is cut into windows of at least ``window`` samples between its ground-truth
    poses; the residual of a window is the ground truth's relative pose minus the
    odometry's (heading wrapped), weighted by its covariance under ``noise`` plus the
    ground truth's (a run's windows jointly: neighbours share a ground-truth pose); the
    weighted least squares are solved by Gauss-Newton from ``drive``'s values, with the
    Jacobians of :func:`odokit.core.drives.parameter_sensitivity`. The covariance is that
    of the weighted normal equations, unscaled (the noise is taken as known);
    ``conservative`` multiplies it by the reduced chi-square when that exceeds 1. Returns
    the fit; parameters the runs do not determine have infinite intervals (see
    :func:`odokit.calibration.drive_fit.fit_drive`, which refuses them)."""
    checked = check_drive_runs(drive, runs)
    w = check_window(window)
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise OdokitInputError(
            f"Expected `iterations` to be a whole number >= 1, got {iterations!r}"
        )
    terms = noise_terms(noise, drive, checked[0].readings, checked[0].dt)
    parts = run_units(drive, checked, terms, w, skip=terms.values == 0)
    white = whiteners(checked, parts, terms.to_variance(terms.values), check_window(chunk, "chunk"))
    fit = gauss_newton(drive, checked, white, iterations)
    if conservative and fit.chi2 > max(fit.dof, 1):
        f = fit.chi2 / max(fit.dof, 1)
        sd = np.sqrt(np.maximum(np.diag(fit.cov), 0.0) * f)
        values = fit.drive.parameter_values()
        intervals = {
            k: (a, b) if not math.isfinite(a) else (v - Z95 * e, v + Z95 * e)
            for (k, (a, b)), v, e in zip(fit.intervals.items(), values, sd, strict=True)
        }
        return replace(fit, cov=fit.cov * f, intervals=intervals, scale=f)
    return fit

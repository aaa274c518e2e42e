"""Any drive's random parameters (its noise's fields) by maximum likelihood of the windows'
residuals, with profile-likelihood intervals (derivations 5-8 of
:mod:`odokit.calibration.drive_fit`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from odokit.calibration.drive_fit._likelihood import (
    Block,
    derivatives,
    deviance,
    minimize,
    profile_interval,
    stack_chunks,
    variance_cov,
)
from odokit.calibration.drive_fit._terms import NoiseTerms, noise_terms
from odokit.calibration.drive_fit._windows import (
    DEFAULT_CHUNK,
    RunUnits,
    chunk_parts,
    relative_poses,
    run_units,
    truth_residuals,
)
from odokit.calibration.drive_fit.run import DriveRun, check_drive_runs
from odokit.calibration.drive_fit.systematic import DEFAULT_WINDOW, check_window
from odokit.core.checks import FloatArray
from odokit.core.drives.base import Drive, DriveNoise
from odokit.errors import OdokitInputError

__all__ = [
    "DriveNoiseFit",
    "fit_drive_noise",
    "free_mask",
    "held_noise",
    "noise_blocks",
    "start_variances",
]


@dataclass(frozen=True)
class DriveNoiseFit:
    """Result of :func:`fit_drive_noise`.

    ``names`` every field of the noise, ``fitted`` those fitted (the others held at their
    start values); ``estimates`` and ``intervals`` (95 %, profile likelihood, lower end 0
    when 0 is inside, upper end inf when the likelihood sets none) in the fields' units;
    ``variance_cov`` ``2 F^-1`` of the fitted terms' variances ``v = field ** power``,
    ``unreached`` a basis of the variance directions the information does not reach."""

    noise: DriveNoise
    names: tuple[str, ...]
    fitted: tuple[str, ...]
    power: tuple[int, ...]
    estimates: dict[str, float]
    intervals: dict[str, tuple[float, float]]
    variance_cov: FloatArray
    unreached: FloatArray
    deviance: float
    windows: int


def free_mask(terms: NoiseTerms, fit: Sequence[str] | None) -> np.ndarray:
    """Which terms are fitted: ``fit`` (names of the noise's fields), default all."""
    if fit is None:
        return np.ones(len(terms.names), bool)
    if isinstance(fit, str) or not all(isinstance(k, str) for k in fit):
        raise OdokitInputError(f"Expected `fit` to be a sequence of field names, got {fit!r}")
    unknown = sorted(set(fit) - set(terms.names))
    if unknown or not fit:
        raise OdokitInputError(
            f"Expected `fit` to name fields of the noise ({', '.join(terms.names)}), got "
            f"{', '.join(unknown) if unknown else 'none'}"
        )
    return np.array([k in fit for k in terms.names])


def noise_blocks(
    drive: Drive, runs: Sequence[DriveRun], parts: Sequence[RunUnits], chunk: int
) -> list[Block]:
    """The chunks' residuals at ``drive``, unit covariances and ground-truth covariance
    (eqs. 1-5), stacked by size."""
    out = []
    for run, (bounds, idx, units, cross) in zip(runs, parts, strict=True):
        e = truth_residuals(run, idx, relative_poses(drive, run.readings, run.dt, bounds))
        for a, b, dense, truth in chunk_parts(run, idx, units, chunk, cross):
            out.append((e[a:b].ravel(), dense, truth))
    return stack_chunks(out)


def start_variances(blocks: Sequence[Block], terms: NoiseTerms, free: np.ndarray) -> FloatArray:
    """The start model's variances; a fitted term at 0 starts at its share of the residuals'
    sum of squares beyond the ground truth's (a method-of-moments split)."""
    v = terms.to_variance(terms.values)
    excess = sum(float(np.sum(b.e * b.e)) - b.fixed_trace for b in blocks)
    tr = np.sum([np.einsum("jgaa->j", b.units) for b in blocks], axis=0)
    need = free & (v <= 0) & (tr > 0)
    if need.any():
        v[need] = max(excess, 1e-3 * float(sum(np.sum(b.e * b.e) for b in blocks))) / (
            need.sum() * tr[need]
        )
    return v


def fit_variances(
    blocks: Sequence[Block], terms: NoiseTerms, free: np.ndarray, v0: FloatArray
) -> tuple[FloatArray, float, FloatArray, FloatArray, FloatArray]:
    """ML variances (eq. 7), ``-2 log L``, ``Cov(v) = 2 F^-1`` of the fitted terms, the
    basis of the directions the information does not reach, and ``F`` (all terms)."""
    v, dev = minimize(blocks, v0, free)
    got = derivatives(blocks, v)
    if got is None or not math.isfinite(dev):
        raise OdokitInputError(
            "Expected the runs' windows to have a positive definite covariance under the "
            f"noise (fields {', '.join(terms.names)}) and `truth_cov`, got a singular one: "
            "give the ground truth's covariance or some noise"
        )
    idx = np.flatnonzero(free)
    cov, null = variance_cov(got[2][np.ix_(idx, idx)])
    return v, dev, cov, null, got[2]


def intervals_of(
    blocks: Sequence[Block],
    terms: NoiseTerms,
    free: np.ndarray,
    v: FloatArray,
    dev: float,
    info: FloatArray,
) -> dict[str, tuple[float, float]]:
    """Profile-likelihood 95 % intervals of the fitted fields (eq. 8), in field units."""
    out = {}
    for j in np.flatnonzero(free):
        lo, hi = profile_interval(blocks, v, dev, int(j), free, info)
        p = terms.power[j]
        out[terms.names[j]] = (lo ** (1 / p), hi ** (1 / p) if math.isfinite(hi) else math.inf)
    return out


def noise_result(
    terms: NoiseTerms,
    free: np.ndarray,
    v: FloatArray,
    dev: float,
    cov: FloatArray,
    null: FloatArray,
    intervals: dict[str, tuple[float, float]],
    windows: int,
) -> DriveNoiseFit:
    fields = terms.to_field(v)
    fitted = tuple(n for n, f in zip(terms.names, free, strict=True) if f)
    return DriveNoiseFit(
        terms.build(fields),
        terms.names,
        fitted,
        terms.power,
        dict(zip(terms.names, fields.tolist(), strict=True)),
        intervals,
        cov,
        null,
        dev,
        windows,
    )


def held_noise(terms: NoiseTerms, v: FloatArray, blocks: Sequence[Block]) -> DriveNoiseFit:
    """The result of fitting no field: the noise as given (variances ``v``), its deviance
    on ``blocks``, no interval."""
    free = np.zeros(len(terms.names), bool)
    windows = sum(b.windows for b in blocks)
    empty = np.zeros((0, 0))
    return noise_result(terms, free, v, deviance(blocks, v), empty, empty, {}, windows)


def fit_drive_noise(
    drive: Drive,
    runs: Sequence[DriveRun],
    noise0: DriveNoise,
    *,
    fit: Sequence[str] | None = None,
    window: int = DEFAULT_WINDOW,
    chunk: int = DEFAULT_CHUNK,
) -> DriveNoiseFit:
    """The fields of a drive's noise (each >= 0) by maximum likelihood, ``drive``'s
    parameters taken as known.

    ``noise0`` is the noise model (a :class:`~odokit.core.drives.base.DriveNoise`
    dataclass, or a sum of them) and the start values; ``fit`` names the fields to fit
    (default all; the others are held). The residuals are the windows' of
    :func:`~odokit.calibration.drive_fit.fit_drive_systematic`, modelled as
    ``N(0, V)``, ``V = sum_j v_j U_j + G``: ``U_j`` each field's covariance of the windows
    per unit of ``v_j = field ** power`` (propagated with
    :func:`odokit.core.drives.propagate`), ``G`` the ground truth's. Intervals: profile
    likelihood, 95 %."""
    checked = check_drive_runs(drive, runs)
    w = check_window(window)
    terms = noise_terms(noise0, drive, checked[0].readings, checked[0].dt)
    free = free_mask(terms, fit)
    parts = run_units(drive, checked, terms, w, skip=~free & (terms.values == 0))
    blocks = noise_blocks(drive, checked, parts, check_window(chunk, "chunk"))
    v, dev, cov, null, info = fit_variances(
        blocks, terms, free, start_variances(blocks, terms, free)
    )
    intervals = intervals_of(blocks, terms, free, v, dev, info)
    windows = sum(b.windows for b in blocks)
    return noise_result(terms, free, v, dev, cov, null, intervals, windows)

"""Any drive's systematic and random parameters together, alternating, judged by the fit
itself (derivations 9-11 of :mod:`odokit.calibration.drive_fit`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from odokit.calibration.drive_fit._terms import NoiseTerms, noise_leaves, noise_terms
from odokit.calibration.drive_fit._windows import DEFAULT_CHUNK, run_units
from odokit.calibration.drive_fit.identifiability import (
    PIECE_SAMPLES,
    Motion,
    MotionCheck,
    judge_drive_fit,
    motion_checks,
    representative_motions,
)
from odokit.calibration.drive_fit.noise import (
    DriveNoiseFit,
    fit_variances,
    free_mask,
    held_noise,
    intervals_of,
    noise_blocks,
    noise_result,
    start_variances,
)
from odokit.calibration.drive_fit.run import DriveRun, check_drive_runs
from odokit.calibration.drive_fit.systematic import (
    DEFAULT_WINDOW,
    DriveSystematicFit,
    check_window,
    gauss_newton,
    whiteners,
)
from odokit.core.checks import FloatArray
from odokit.core.drives.base import Drive, DriveNoise
from odokit.errors import OdokitInputError, UndeterminedError

__all__ = ["ROUNDS", "DriveFit", "fit_drive"]

ROUNDS = 10  # at most this many alternations of the two fits
_CHANGE = 0.01  # stop when no estimate moves by more than this many standard errors


@dataclass(frozen=True)
class DriveFit:
    """Result of :func:`fit_drive`.

    ``drive`` and ``noise`` the fitted models; ``parameter_cov`` (P, P) the systematic
    parameters' covariance (give it to :func:`odokit.core.drives.propagate` as
    ``parameter_cov``); ``estimates`` and ``intervals`` (95 %) of every parameter and
    fitted noise field, by name; ``systematic`` and ``noise_fit`` the two fits' own
    results; ``determined`` the identifiability decision (always True unless
    ``conservative``: the fit refuses otherwise), ``reason`` why not; with
    ``conservative``, ``noise`` holds the upper ends of the fields' intervals."""

    drive: Drive
    noise: DriveNoise
    parameter_cov: FloatArray
    estimates: dict[str, float]
    intervals: dict[str, tuple[float, float]]
    systematic: DriveSystematicFit
    noise_fit: DriveNoiseFit
    determined: bool
    reason: str
    conservative: bool
    checks: tuple[MotionCheck, ...]
    rounds: int

    def as_dict(self) -> dict[str, object]:
        def num(x: float) -> float | None:
            return x if math.isfinite(x) else None

        return {
            "kind": self.drive.kind,
            "estimates": self.estimates,
            "intervals": {k: [num(a), num(b)] for k, (a, b) in self.intervals.items()},
            "parameter_cov": self.parameter_cov.tolist(),
            "noise": dict(zip(self.noise_fit.names, _fields(self.noise), strict=True)),
            "chi2": self.systematic.chi2,
            "dof": self.systematic.dof,
            "windows": self.systematic.windows,
            "determined": self.determined,
            "reason": self.reason,
            "conservative": self.conservative,
            "rounds": self.rounds,
        }


def _fields(noise: DriveNoise) -> list[float]:
    return [v for _, _, v in noise_leaves(noise, ())]


def _moved(old: FloatArray, new: FloatArray, se: FloatArray) -> bool:
    scale = np.where(se > 0, se, np.maximum(np.abs(new), 1e-300))
    return bool(np.any(np.abs(new - old) > _CHANGE * scale))


def fit_drive(
    drive: Drive,
    runs: Sequence[DriveRun],
    noise0: DriveNoise,
    *,
    fit: Sequence[str] | None = None,
    window: int = DEFAULT_WINDOW,
    chunk: int = DEFAULT_CHUNK,
    motions: Sequence[Motion] | None = None,
    conservative: bool = False,
) -> DriveFit:
    """Calibrate a drive: its systematic parameters and its noise, from runs with ground
    truth, with 95 % intervals, refusing runs that do not determine them.

    Parameters
    ----------
    drive : Drive
        The nominal drive (start values of ``drive.parameters``; its other fields kept).
    runs : sequence of DriveRun
        Runs with ground truth (:func:`~odokit.calibration.drive_fit.drive_run`).
    noise0 : DriveNoise
        The noise model and its start values (a sum of noises is fine).
    fit : sequence of str, optional
        The noise fields to fit (default all; the others held at ``noise0``'s values);
        empty (``()``): none, the systematic parameters alone with the noise held known
        (one Gauss-Newton fit weighted by ``noise0``, eq. 9; checks 1-2 of
        :mod:`~odokit.calibration.drive_fit.identifiability`).
    window, chunk : int
        Samples per window (at least; between ground-truth poses) and windows per chunk.
    motions : sequence of (readings, dt), optional
        The motions the robot will make, on which the calibration is judged (default the
        drive's example path in pieces of 100 samples).
    conservative : bool
        Instead of refusing runs whose noise on the motions (or a parameter's precision)
        is not determined, return the noise at the upper ends of its fields' intervals,
        ``determined`` False and the reason. Parameters or fields with no bound at all
        still refuse.

    Raises
    ------
    UndeterminedError
        The runs do not determine a parameter or the covariance on the motions (module
        :mod:`~odokit.calibration.drive_fit.identifiability`); the message names it and
        the motions to record.
    """
    checked = check_drive_runs(drive, runs)
    w, c = check_window(window), check_window(chunk, "chunk")
    if not isinstance(conservative, bool):
        raise OdokitInputError(f"Expected `conservative` to be True or False, got {conservative!r}")
    pieces = representative_motions(drive, motions, PIECE_SAMPLES)
    terms = noise_terms(noise0, drive, checked[0].readings, checked[0].dt)
    held = fit is not None and not isinstance(fit, str) and len(fit) == 0
    free = np.zeros(len(terms.names), bool) if held else free_mask(terms, fit)
    sysfit, nfit, rounds = _alternate(drive, checked, terms, free, w, c)
    zeros = tuple(k for k in drive.parameters if getattr(drive, k) == 0.0)
    checks = motion_checks(sysfit.drive, terms, nfit, sysfit, pieces, zeros)
    verdict = judge_drive_fit(drive, sysfit, nfit, checks, pieces)
    if not verdict.determined and (verdict.fatal or not conservative):
        raise UndeterminedError(verdict.reason, verdict.names, fatal=verdict.fatal)
    out_noise = nfit.noise
    if conservative:
        upper = np.array(
            [
                nfit.intervals[k][1] if k in nfit.intervals else nfit.estimates[k]
                for k in terms.names
            ]
        )
        out_noise = terms.build(upper)
    estimates = dict(zip(drive.parameters, sysfit.drive.parameter_values().tolist(), strict=True))
    estimates.update({k: nfit.estimates[k] for k in nfit.fitted})
    return DriveFit(
        sysfit.drive,
        out_noise,
        sysfit.cov,
        estimates,
        {**sysfit.intervals, **nfit.intervals},
        sysfit,
        nfit,
        verdict.determined,
        verdict.reason,
        conservative,
        checks,
        rounds,
    )


def _alternate(
    drive: Drive,
    checked: Sequence[DriveRun],
    terms: NoiseTerms,
    free: np.ndarray,
    w: int,
    c: int,
) -> tuple[DriveSystematicFit, DriveNoiseFit, int]:
    """Derivation 11: the two fits alternated until nothing moves, then the intervals;
    with no field free, the systematic fit alone weighted by the noise as given."""
    held = not free.any()
    skip = ~free & (terms.values == 0)  # held at 0: no unit covariance needed
    parts = run_units(drive, checked, terms, w, skip)
    if held:  # fit=(): the noise known, no alternation
        v = terms.to_variance(terms.values)
    else:
        v = start_variances(noise_blocks(drive, checked, parts, c), terms, free)
    current, rounds = drive, 0
    for rounds in range(1, 0 if held else ROUNDS + 1):
        sysfit = gauss_newton(current, checked, whiteners(checked, parts, v, c))
        parts = run_units(sysfit.drive, checked, terms, w, skip)
        blocks = noise_blocks(sysfit.drive, checked, parts, c)
        v_new, dev, cov, null, info = fit_variances(blocks, terms, free, v)
        se_p = np.sqrt(np.maximum(np.diag(sysfit.cov), 0.0))
        se_v = np.zeros(v.size)
        se_v[free] = np.sqrt(np.maximum(np.diag(cov), 0.0))
        done = not _moved(current.parameter_values(), sysfit.drive.parameter_values(), se_p)
        done = done and not _moved(v, v_new, se_v)
        current, v = sysfit.drive, v_new
        if done and rounds > 1:
            break
    sysfit = gauss_newton(current, checked, whiteners(checked, parts, v, c))
    if held:
        return sysfit, held_noise(terms, v, noise_blocks(sysfit.drive, checked, parts, c)), 0
    intervals = intervals_of(blocks, terms, free, v, dev, info)
    windows = sum(b.windows for b in blocks)
    return sysfit, noise_result(terms, free, v, dev, cov, null, intervals, windows), rounds

"""The fit of logged runs (``odokit calibrate drive``): each log's readings with its
ground truth at some sample boundaries (:func:`odokit.io.drive_calibration.read_drive_runs`
reads them), the ground truth's noise white of standard deviations ``truth_sigma``
(default a motion-capture system's, :data:`odokit.core.stats.GROUND_TRUTH_SIGMA`), fitted
by :func:`~odokit.calibration.drive_fit.fit_drive`; and the provenance table a calibrated
robot file records."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from odokit.calibration.drive_fit.fit import DriveFit, fit_drive
from odokit.calibration.drive_fit.run import drive_run
from odokit.calibration.drive_fit.systematic import DEFAULT_WINDOW
from odokit.core.checks import FloatArray, as_finite
from odokit.core.drives.base import Drive, DriveNoise
from odokit.core.stats import GROUND_TRUTH_SIGMA
from odokit.errors import OdokitInputError

__all__ = ["LoggedRunLike", "calibration_table", "fit_logged_runs"]


class LoggedRunLike(Protocol):
    """A log's ``readings`` (N, R), ``dt`` (N,), ground truth ``truth`` (M, 3) at the
    sample boundaries ``at`` (M,)."""

    @property
    def readings(self) -> FloatArray: ...
    @property
    def dt(self) -> FloatArray: ...
    @property
    def at(self) -> np.ndarray: ...
    @property
    def truth(self) -> FloatArray: ...


def fit_logged_runs(
    drive: Drive,
    noise: DriveNoise,
    runs: Sequence[LoggedRunLike],
    *,
    truth_sigma: ArrayLike = GROUND_TRUTH_SIGMA,
    fit: Sequence[str] | None = None,
    window: int = DEFAULT_WINDOW,
    conservative: bool = False,
) -> DriveFit:
    """:func:`fit_drive` from ``drive`` and ``noise`` on logged runs (module docstring);
    raises :class:`~odokit.errors.UndeterminedError` when they do not determine a
    parameter (unless ``conservative``)."""
    sigma = as_finite(truth_sigma, "truth_sigma")
    if sigma.shape != (3,) or np.any(sigma <= 0):
        raise OdokitInputError(
            f"Expected `truth_sigma` to be 3 standard deviations > 0, got {sigma}"
        )
    cov = np.diag(sigma**2)
    built = [drive_run(drive, r.readings, r.truth, r.dt, at=r.at, truth_cov=cov) for r in runs]
    return fit_drive(drive, built, noise, fit=fit, window=window, conservative=conservative)


def calibration_table(got: DriveFit, by: str, sources: Sequence[str]) -> dict[str, object]:
    """The ``[calibration]`` table of a robot file written from ``got``: ``by`` what made
    it, ``sources`` its inputs, ``conservative``, ``determined`` (and ``reason``), the
    noise fields fitted (``noise_fitted``) and those ``noise_held`` at the input's values
    (not fitted: all of them with ``fit=()``), and the ``estimates`` and 95 %
    ``intervals`` of every parameter and fitted noise field."""
    nf = got.noise_fit
    return {
        "by": by,
        "sources": list(sources),
        "conservative": got.conservative,
        "determined": got.determined,
        "reason": got.reason or None,
        "noise_fitted": list(nf.fitted),
        "noise_held": [k for k in nf.names if k not in nf.fitted],
        "estimates": dict(got.estimates),
        "intervals": {k: [float(a), float(b)] for k, (a, b) in got.intervals.items()},
    }

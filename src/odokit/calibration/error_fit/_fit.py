"""The fit of :mod:`odokit.calibration.error_fit` and its result (the model, the
derivations and the selection protocol are in the package docstring).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from threadpoolctl import threadpool_limits

from odokit.calibration.error_fit._blocks import (
    FIXED_EFFECTS,
    ROBOT_TERMS,
    VARIANCE_TERMS,
    build_block,
)
from odokit.calibration.error_fit._likelihood import Fit, stack
from odokit.calibration.error_fit._profile import profile_interval
from odokit.calibration.error_fit._select import TERMS, SelectionStep, Selector, json_number
from odokit.calibration.error_fit._windows import windowed
from odokit.calibration.runs import RunWithTruth, check_robot, check_runs, wheel_distances
from odokit.core.checks import FloatArray, as_cov, as_positive_scalar
from odokit.core.error_model import ErrorModel, SlipNoise, WheelNoise
from odokit.core.kinematics import integrate
from odokit.core.robot import DiffDrive
from odokit.core.stats import wrap_angle
from odokit.errors import OdokitInputError

__all__ = [
    "TERMS",
    "ErrorModelFit",
    "SelectionStep",
    "end_error",
    "end_prediction",
    "fit_error_model",
]


@dataclass(frozen=True)
class ErrorModelFit:
    """The fitted error model (see the module docstring).

    Attributes
    ----------
    noise : WheelNoise or ErrorModel
        ``WheelNoise(k_left, k_right) + SlipNoise(...)``, or the wheel noise alone when no
        slip term is in the model.
    parameters : dict
        Estimates by name, SI units; standard deviations for the variance terms
        (``k_left``, ``k_right`` m^(1/2), ``along`` m^(1/2), ``turn_along`` m rad^(-1/2),
        ``turn_heading`` rad^(1/2), ``gt_pos`` m, ``gt_head`` rad, ``tau`` s), values for the
        fixed effects (``mu_tau`` s, ``lever_x``, ``lever_y`` m).
    intervals : dict
        Name -> ``(lo, hi)``, ``1 - alpha`` profile-likelihood interval (empty when the
        fit was asked for none: ``fit_error_model(..., intervals=False)``).
    gt_sigma : (float, float)
        GT noise, position (m) and heading (rad).
    start_clock : (float, float)
        Start-clock offset mean and standard deviation, s (0 when not in the model).
    lever_arm : (float, float)
        Marker lever arm x, y in the robot frame, m (0 when not in the model).
    selection : tuple of SelectionStep
        Every model tried (only the fitted one when ``select=False``).
    deviance : float
        -2 log L of the model, GT scatter included.
    n_obs : int
        Number of error components (3 per observed point).
    terms : tuple of str
        The model's terms.
    fixed_cov : tuple
        Covariance of the fixed-effect estimates ``(mu_tau, lever_x, lever_y)``, 3 x 3
        (zero rows for effects not in the model).
    calibration_cov : tuple or None
        The ``calibration_cov`` the fit used.
    runs : tuple of dict
        Per run: ``kind``, ``group``, ``points`` (observed points).
    every : float or None
        The windows' length (s) of a whole-motion fit; None for the standstill errors.
    """

    noise: WheelNoise | ErrorModel
    parameters: dict[str, float]
    intervals: dict[str, tuple[float, float]]
    gt_sigma: tuple[float, float]
    start_clock: tuple[float, float]
    lever_arm: tuple[float, float]
    selection: tuple[SelectionStep, ...]
    deviance: float
    n_obs: int
    terms: tuple[str, ...]
    fixed_cov: tuple[tuple[float, ...], ...]
    calibration_cov: tuple[tuple[float, ...], ...] | None
    runs: tuple[dict[str, object], ...]
    every: float | None = None

    def as_dict(self) -> dict[str, object]:
        """JSON-friendly form (infinite interval ends as None)."""
        return {
            "noise": self.noise.parameters(),
            "parameters": dict(self.parameters),
            "intervals": {
                k: [json_number(lo), json_number(hi)] for k, (lo, hi) in self.intervals.items()
            },
            "gt_sigma": list(self.gt_sigma),
            "start_clock": list(self.start_clock),
            "lever_arm": list(self.lever_arm),
            "selection": [s.as_dict() for s in self.selection],
            "deviance": self.deviance,
            "n_obs": self.n_obs,
            "terms": list(self.terms),
            "fixed_cov": [list(r) for r in self.fixed_cov],
            "calibration_cov": None
            if self.calibration_cov is None
            else [list(r) for r in self.calibration_cov],
            "runs": [dict(r) for r in self.runs],
            "every": self.every,
        }


def _labels(value: object, n: int, name: str) -> list[str]:
    if value is None:
        return [""] * n
    if isinstance(value, str | bytes) or not isinstance(value, Sequence) or len(value) != n:
        raise OdokitInputError(
            f"Expected `{name}` to be a sequence of {n} labels (one per run), got {value!r}"
        )
    return [str(v) for v in value]


def _check_terms(terms: object) -> tuple[str, ...]:
    if isinstance(terms, str) or not isinstance(terms, Sequence):
        raise OdokitInputError(
            f"Expected `terms` to be a sequence of names from {TERMS}, got {terms!r}"
        )
    bad = [t for t in terms if t not in TERMS]
    if bad or len(set(terms)) != len(terms):
        raise OdokitInputError(
            f"Expected `terms` to be distinct names from {TERMS}, got {list(terms)!r}"
        )
    if not any(t in VARIANCE_TERMS for t in terms):
        raise OdokitInputError(
            f"Expected `terms` to hold at least one variance term, got {list(terms)!r}"
        )
    return tuple(terms)


def _check_alpha(alpha: object) -> float:
    try:
        a = float(alpha)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        a = math.nan
    if isinstance(alpha, bool) or not 0.0 < a < 1.0:
        raise OdokitInputError(f"Expected `alpha` to be a number in (0, 1), got {alpha!r}")
    return a


def fit_error_model(
    runs: Sequence[RunWithTruth],
    robot: DiffDrive,
    *,
    kinds: Sequence[str] | None = None,
    groups: Sequence[str] | None = None,
    terms: Sequence[str] = TERMS,
    select: bool = True,
    calibration_cov: FloatArray | None = None,
    alpha: float = 0.05,
    every: float | None = None,
    intervals: bool = True,
) -> ErrorModelFit:
    """Fit the random error model to runs with ground truth (module docstring).

    Parameters
    ----------
    runs : sequence of RunWithTruth
        Runs with ground truth (:mod:`odokit.calibration.runs`), possibly clock-aligned.
    robot : DiffDrive
        The (calibrated) geometry the odometry is computed with.
    kinds, groups : sequence of str, optional
        Per-run labels (motion kind, recording set), carried into the report.
    terms : sequence of str
        Terms from :data:`TERMS`; with ``select`` the candidate pool (see the module
        docstring), else the model fitted as it is.
    select : bool
        Forward selection (True) or the fixed model ``terms`` (False).
    calibration_cov : array_like, shape (3, 3), optional
        Covariance of the relative systematic parameters ``(dD_L / D_L, dD_R / D_R,
        dB / B)``, entering as ``J Sigma J^T`` across all points (derivation 5).
    alpha : float
        Level of the selection tests, and ``1 - alpha`` of the intervals.
    every : float, optional
        Observe the whole motion: windows of ``every`` seconds of encoder time (cut at the
        standstills too), each as the relative pose of its end seen from its start
        (:mod:`odokit.calibration.error_fit._windows`; clock-sensitive, derivation 3b of
        :mod:`odokit.calibration.error_fit._blocks`); default: the errors at the standstills.
    intervals : bool
        Compute the profile-likelihood intervals (most of a fit's time); False leaves
        ``intervals`` empty, for callers that use only the estimates (a cross-validation's
        folds).

    Returns
    -------
    ErrorModelFit

    Raises
    ------
    OdokitInputError
        Bad input, naming the argument; or a model whose fixed effects the runs do not
        identify (naming ``terms``).
    """
    rb = check_robot(robot)
    checked = check_runs(runs, robot=rb)
    if not checked:
        raise OdokitInputError("Expected `runs` to hold at least one run, got none")
    kind_l, group_l = _labels(kinds, len(checked), "kinds"), _labels(groups, len(checked), "groups")
    terms_t = _check_terms(terms)
    if not isinstance(select, bool):
        raise OdokitInputError(f"Expected `select` to be True or False, got {select!r}")
    cal = None if calibration_cov is None else as_cov(calibration_cov, "calibration_cov")
    a = _check_alpha(alpha)
    step = None if every is None else _check_every(every, checked)
    if not isinstance(intervals, bool):
        raise OdokitInputError(f"Expected `intervals` to be True or False, got {intervals!r}")
    with threadpool_limits(limits=1, user_api="blas"):  # many small matrices: one BLAS
        # thread is 20 times faster than several on a loaded two-core machine
        return _fit(checked, rb, kind_l, group_l, terms_t, select, cal, a, step, intervals)


# the windows: at least this many encoder samples each (a shorter window is sampling noise),
# and at most this many entries in the runs' joint covariance blocks, sum of (3 K)^2 over
# runs of K points (1e7 float64 entries: 80 MB for each matrix the fit keeps per block; it
# keeps about five, so the fit stays under half a gigabyte)
MIN_WINDOW_SAMPLES = 5
MAX_BLOCK_ENTRIES = 10_000_000


def _check_every(every: float, runs: list[RunWithTruth]) -> float:
    """``every`` bounded by the sampling (``MIN_WINDOW_SAMPLES`` samples a window) and the
    work by the data (``MAX_BLOCK_ENTRIES``)."""
    step = as_positive_scalar(every, "every")
    t = [np.asarray(r.t, dtype=float) for r in runs]
    dt = float(np.median(np.concatenate([np.diff(x) for x in t])))
    low = MIN_WINDOW_SAMPLES * dt
    if step < low:
        raise OdokitInputError(
            f"Expected `every` >= {low:.3g} s ({MIN_WINDOW_SAMPLES} samples of {dt:.3g} s), got "
            f"{step:.3g}: a shorter window holds sampling noise, not motion"
        )
    span = np.array([x[-1] - x[0] for x in t])
    entries = float(np.sum((3.0 * (np.floor(span / step) + 2)) ** 2))
    if entries > MAX_BLOCK_ENTRIES:
        # the smallest step that fits: sum (3 (span / s + 2))^2 <= budget, solved on the
        # dominant term sum (3 span / s)^2
        least = 3.0 * float(np.sqrt(np.sum(span**2) / MAX_BLOCK_ENTRIES))
        raise OdokitInputError(
            f"Expected `every` >= {least:.3g} s for these {len(runs)} runs "
            f"({float(span.sum()):.0f} s of motion): {step:.3g} s makes covariance blocks of "
            f"{entries:.3g} entries, more than the {MAX_BLOCK_ENTRIES:.3g} the fit allows"
        )
    return step


def _fit(
    checked: list[RunWithTruth],
    rb: DiffDrive,
    kind_l: list[str],
    group_l: list[str],
    terms_t: tuple[str, ...],
    select: bool,
    cal: FloatArray | None,
    a: float,
    step: float | None,
    with_intervals: bool = True,
) -> ErrorModelFit:
    blocks = [build_block(r, rb, every=step) for r in checked]
    if step is not None:  # the points along the motion as windows (derivation 12)
        blocks = [windowed(b) for b in blocks]
    data = stack(blocks, cal)
    sel = Selector(data, a)
    chosen = sel.run(terms_t) if select else list(terms_t)
    if not select:
        sel.row(chosen, None, math.nan, math.nan, True)
    best = sel.get(chosen)
    if not math.isfinite(best.deviance):
        raise OdokitInputError(
            f"Expected `terms` to be identified by these runs, but the model {list(chosen)!r} "
            "has no finite likelihood (a fixed effect without signal, or no variance term)"
        )
    names = [*best.model.free, *best.model.fixed]
    intervals = {k: profile_interval(data, best, k, a) for k in names} if with_intervals else {}
    per_run = tuple(
        {"kind": k, "group": g, "points": int(b.idx.size)}
        for k, g, b in zip(kind_l, group_l, blocks, strict=True)
    )
    return replace(_result(best, intervals, tuple(sel.rows), data.n, cal, per_run), every=step)


def _result(
    best: Fit,
    intervals: dict[str, tuple[float, float]],
    rows: tuple[SelectionStep, ...],
    n_obs: int,
    cal: FloatArray | None,
    per_run: tuple[dict[str, object], ...],
) -> ErrorModelFit:
    sd = best.sd
    fx = dict(zip(best.model.fixed, best.beta.tolist(), strict=True))
    params = {k: sd[k] for k in best.model.free} | fx
    wheel = WheelNoise(sd.get("k_left", 0.0), sd.get("k_right", 0.0))
    slip_in = [k for k in ROBOT_TERMS[2:] if k in best.model.free]
    noise: WheelNoise | ErrorModel = (
        wheel + SlipNoise(*(sd.get(k, 0.0) for k in ROBOT_TERMS[2:])) if slip_in else wheel
    )
    fcov = np.zeros((3, 3))
    ix = [FIXED_EFFECTS.index(f) for f in best.model.fixed]
    fcov[np.ix_(ix, ix)] = best.beta_cov
    return ErrorModelFit(
        noise,
        params,
        intervals,
        (sd.get("gt_pos", 0.0), sd.get("gt_head", 0.0)),
        (fx.get("mu_tau", 0.0), sd.get("tau", 0.0)),
        (fx.get("lever_x", 0.0), fx.get("lever_y", 0.0)),
        rows,
        best.deviance,
        n_obs,
        tuple(
            t
            for t in TERMS
            if t in best.model.free
            or t in best.model.fixed
            or (t == "lever" and "lever_x" in best.model.fixed)
        ),
        tuple(tuple(r) for r in fcov.tolist()),
        None if cal is None else tuple(tuple(r) for r in cal.tolist()),
        per_run,
    )


def end_error(run: RunWithTruth, robot: DiffDrive) -> FloatArray:
    """A run's end error: GT minus odometry at its last pose, heading wrapped, (3,)."""
    r = check_runs([run], "run")[0]
    rb = check_robot(robot)
    dl, dr = wheel_distances(r, rb)
    e: FloatArray = np.asarray(r.gt, float)[-1] - integrate(dl, dr, rb.wheel_base)[-1]
    e[2] = float(wrap_angle(e[2]))
    return e


def end_prediction(
    fit: ErrorModelFit, run: RunWithTruth, robot: DiffDrive
) -> tuple[FloatArray, FloatArray]:
    """Predicted end error of any run (e.g. held out) under a fitted model.

    Returns the expected end error :func:`end_error` (the fixed effects: start-clock mean,
    lever arm), shape (3,), and its covariance (3, 3): robot terms, GT noise at the origin
    and the end, start-clock variance, the fit's calibration term, and the uncertainty of
    the fixed-effect estimates.
    """
    if not isinstance(fit, ErrorModelFit):
        raise OdokitInputError(f"Expected `fit` to be an ErrorModelFit, got {type(fit).__name__}")
    r = check_runs([run], "run")[0]
    b = build_block(r, check_robot(robot), at_end=True)
    p = fit.parameters
    beta = np.array([p.get(f, 0.0) for f in FIXED_EFFECTS])
    mean: FloatArray = b.x @ beta
    cov = b.x @ np.array(fit.fixed_cov) @ b.x.T
    for k in VARIANCE_TERMS:
        if p.get(k, 0.0):
            cov = cov + p[k] ** 2 * b.units[k]
    if fit.calibration_cov is not None:
        cov = cov + b.jsys @ np.array(fit.calibration_cov) @ b.jsys.T
    return mean, 0.5 * (cov + cov.T)

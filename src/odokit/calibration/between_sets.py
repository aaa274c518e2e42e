"""How much the systematic parameters move between recording sets, and what to put in a robot.

A robot calibrated on several recording sets (days, floors, loads) is used on a set it has
not seen. Its geometry ``theta = (left_scale, right_scale, wheel_base)`` (the conventions of
:mod:`odokit.core.systematic`, relative to the calibrated robot) differs from set to set:
tyre scrub changes with the mix of curvatures, the floor and the load change the effective
diameters. The error of the calibrated geometry on a new set is then not the fit's own
parameter covariance but that plus the between-set variation. Derivations, numbered as the
lines that implement them:

1. Per set ``i = 1..m``: :func:`~odokit.calibration.trajectory.calibrate_trajectory` on its
   runs alone gives ``theta_i`` and its within-set covariance ``W_i`` (scaled by the reduced
   chi-square when above 1): its ``cov_sandwich``, which counts that adjacent windows share
   a ground-truth sample. The independent-window ``cov`` overstates the scales' error
   (1.3-1.6 times in sd on synthetic truth), so ``Q - mean(W_i)`` of derivation 3 came out
   near 0 and the scales' between-set sd interval covered the truth in only 60-66 % of
   synthetic data sets (``docs/research/between_sets/synthetic.txt`` before the fix).
2. Random effects: ``theta_i = mu + b_i + eps_i``, ``b_i ~ N(0, Sigma_b)`` (the set's own
   geometry), ``eps_i ~ N(0, W_i)`` (its estimation error), all independent.
3. Method of moments (the unweighted multivariate DerSimonian-Laird estimator): the
   sample covariance ``Q = sum (theta_i - theta_bar)(theta_i - theta_bar)^T / (m - 1)``
   has expectation ``Sigma_b + mean(W_i)``, so ``Sigma_b = Q - mean(W_i)``, projected on
   the positive semi-definite cone (negative eigenvalues set to 0).
4. Interval of each parameter's between-set sd ``tau`` (Q-profile, Viechtbauer 2007):
   with weights ``w_i = 1 / (W_i,jj + tau^2)`` and the weighted mean ``theta_w``, the
   generalised ``Q(tau^2) = sum w_i (theta_i,j - theta_w)^2`` is ``chi2(m - 1)`` at the
   true ``tau^2`` and decreases in ``tau^2``; the ``1 - alpha`` interval is where
   ``chi2_{alpha/2} <= Q <= chi2_{1-alpha/2}`` (0 when even ``Q(0)`` is below the upper
   quantile's partner). The interval of the mean: ``theta_bar +- t_{m-1} sqrt(Q_jj / m)``.
5. The robot's geometry is the pooled calibration on all sets' runs, to first order the
   fixed-effect GLS combination ``theta_hat = sum_i A_i theta_i`` with
   ``A_i = (sum_j W_j^-1)^-1 W_i^-1``. Under derivation 2 its error covariance is
   ``V = sum_i A_i (Sigma_b + W_i) A_i^T`` (the calibration's own uncertainty, between-set
   variation included: not the pooled fit's covariance, which assumes one geometry).
6. A run on a new set has the parameter error ``theta_new - theta_hat`` with covariance
   ``Sigma_p = Sigma_b + V`` (derivation 5 independent of the new set's ``b``), the
   :class:`~odokit.core.systematic_uncertainty.SystematicUncertainty` of the robot.
6b. ``Sigma_b`` is estimated from ``m`` sets, so the plug-in ``N(0, Sigma_b + V)``
   under-covers a new set (seeded synthetic sets, ``m = 10``: 89-92 % inside the nominal
   95 % interval; ``tests/test_systematic_uncertainty.py``). As for a prediction interval
   with an estimated variance, the whole ``Sigma_p`` is multiplied by
   ``c_m = (t_{m-1}(0.975) / z(0.975))^2`` (1.33 at ``m = 10``, 1.20 at 15, -> 1).

Why a random effect per set, not per run: a set's runs share the day's floor, load and tyres
(December's per-set wheel bases differ by more than their errors), and a per-run effect is
unidentified from a run's windows, confounded with the wheel noise. With few sets
(``m < 5``) ``Sigma_b`` is poorly determined and the result says so (``intervals``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.stats import chi2, norm, t

from odokit.calibration.runs import RunWithTruth, check_robot
from odokit.calibration.trajectory import TrajectoryCalibration, calibrate_trajectory
from odokit.core.checks import FloatArray
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import UNCERTAIN_PARAMETERS, SystematicUncertainty
from odokit.errors import ImplausibleInputError, OdokitInputError

__all__ = [
    "BetweenSets",
    "SetEstimate",
    "SystematicTerm",
    "between_set_moments",
    "fit_between_sets",
    "predictive_inflation",
    "relative_cov",
    "set_calibrations",
    "systematic_term",
]


@dataclass(frozen=True)
class SetEstimate:
    """One set's own geometry (derivation 1), relative to the robot it was fitted from."""

    name: str
    theta: FloatArray  # (left_scale, right_scale, wheel_base): fractions, m
    cov: FloatArray  # W_i, 3 x 3
    runs: int
    calibration: TrajectoryCalibration | None = None


@dataclass(frozen=True)
class BetweenSets:
    """The between-set estimate (module docstring).

    Attributes
    ----------
    names : tuple of str
        ``("left_scale", "right_scale", "wheel_base")``: fractions, fractions, m.
    sets : tuple of SetEstimate
        The per-set estimates used.
    mean : ndarray, shape (3,)
        ``theta_bar``, the unweighted mean of the sets' geometries (relative to the robot).
    between : ndarray, shape (3, 3)
        ``Sigma_b`` (derivation 3).
    mean_cov : ndarray, shape (3, 3)
        ``V``, the robot's geometry's error covariance (derivation 5).
    intervals : dict
        Per parameter: ``sd`` (between-set sd, Q-profile interval, derivation 4) and
        ``mean`` (interval of the mean), each ``(estimate, lo, hi)``.
    alpha : float
    excluded : tuple of str
        Sets left out because their runs do not determine every parameter.
    """

    names: tuple[str, ...]
    sets: tuple[SetEstimate, ...]
    mean: FloatArray
    between: FloatArray
    mean_cov: FloatArray
    intervals: dict[str, dict[str, tuple[float, float, float]]]
    alpha: float
    excluded: tuple[str, ...] = ()

    @property
    def m(self) -> int:
        """Number of sets."""
        return len(self.sets)

    @property
    def inflation(self) -> float:
        """``c_m`` of derivation 6b."""
        return predictive_inflation(self.m)

    def uncertainty(self) -> SystematicUncertainty:
        """The robot's :class:`SystematicUncertainty` on a new set (derivations 6, 6b):
        ``c_m (Sigma_b + V)``, of which ``c_m Sigma_b`` between sets."""
        c = self.inflation
        return SystematicUncertainty(
            self.names, c * (self.between + self.mean_cov), c * self.between, sets=self.m
        )

    def as_dict(self) -> dict[str, object]:
        return {
            "names": list(self.names),
            "sets": [
                {
                    "name": s.name,
                    "theta": s.theta.tolist(),
                    "sd": np.sqrt(np.diag(s.cov)).tolist(),
                    "runs": s.runs,
                }
                for s in self.sets
            ],
            "mean": self.mean.tolist(),
            "between": self.between.tolist(),
            "between_sd": np.sqrt(np.diag(self.between)).tolist(),
            "mean_cov": self.mean_cov.tolist(),
            "intervals": {k: {a: list(b) for a, b in v.items()} for k, v in self.intervals.items()},
            "alpha": self.alpha,
            "excluded": list(self.excluded),
        }


def predictive_inflation(m: int) -> float:
    """``c_m = (t_{m-1}(0.975) / z(0.975))^2``, derivation 6b (``m >= 2`` sets)."""
    return float((t.ppf(0.975, m - 1) / norm.ppf(0.975)) ** 2)


def relative_cov(uncertainty: SystematicUncertainty, robot: DiffDrive) -> FloatArray:
    """``Sigma_p`` in the error fit's relative parameters ``(dD_L / D_L, dD_R / D_R, dB / B)``
    (its ``calibration_cov``), shape (3, 3); a parameter not in ``uncertainty`` has none."""
    if not isinstance(uncertainty, SystematicUncertainty):
        raise OdokitInputError(
            "Expected `uncertainty` to be a SystematicUncertainty, got "
            f"{type(uncertainty).__name__}"
        )
    rb = check_robot(robot)
    scale = {"left_scale": 1.0, "right_scale": 1.0, "wheel_base": 1.0 / rb.wheel_base}
    j = np.zeros((3, len(uncertainty.names)))
    for a, n in enumerate(uncertainty.names):
        j[UNCERTAIN_PARAMETERS.index(n), a] = scale[n]
    out: FloatArray = j @ uncertainty.cov @ j.T
    return out


def _relative(cal: TrajectoryCalibration, robot: DiffDrive) -> tuple[FloatArray, FloatArray]:
    """A set's calibrated geometry and covariance in the parameters of derivation 1.

    ``left_scale = D_L,set / D_L - 1`` (the wheel truly travels ``1 + e`` times what the
    robot's diameter gives), likewise right; ``wheel_base = B_set - B``.
    """
    scale = np.array([1.0 / robot.left_diameter, 1.0 / robot.right_diameter, 1.0])
    r = cal.robot
    theta = np.array(
        [
            r.left_diameter / robot.left_diameter - 1.0,
            r.right_diameter / robot.right_diameter - 1.0,
            r.wheel_base - robot.wheel_base,
        ]
    )
    cov = cal.cov if cal.cov_sandwich is None else cal.cov_sandwich
    return theta, cov * np.outer(scale, scale)


def _q_profile(y: FloatArray, v: FloatArray, alpha: float) -> tuple[float, float, float]:
    """Derivation 4 for one parameter: (Paule-Mandel estimate, lo, hi) of the sd."""
    m = y.size

    def q(tau2: float) -> float:
        w = 1.0 / (v + tau2)
        mu = float(np.sum(w * y) / np.sum(w))
        return float(np.sum(w * (y - mu) ** 2))

    def root(target: float) -> float:
        if q(0.0) <= target:
            return 0.0
        hi = max(float(np.var(y)) * 10.0, 1e-300)
        while q(hi) > target:
            hi *= 10.0
        return float(brentq(lambda s: q(s) - target, 0.0, hi, xtol=1e-15 * hi, rtol=1e-12))

    est = root(m - 1.0)  # Paule-Mandel: Q(tau^2) = its expectation
    lo = root(float(chi2.ppf(1.0 - 0.5 * alpha, m - 1)))
    hi = root(float(chi2.ppf(0.5 * alpha, m - 1)))
    return math.sqrt(est), math.sqrt(lo), math.sqrt(hi)


def between_set_moments(
    thetas: Sequence[FloatArray] | FloatArray,
    covs: Sequence[FloatArray] | FloatArray,
    *,
    alpha: float = 0.05,
    names: tuple[str, ...] = UNCERTAIN_PARAMETERS,
) -> tuple[FloatArray, FloatArray, FloatArray, dict[str, dict[str, tuple[float, float, float]]]]:
    """Derivations 3-5 on per-set estimates ``thetas`` (m, p) with covariances (m, p, p).

    Returns ``(mean, Sigma_b, V, intervals)`` (see :class:`BetweenSets`).
    """
    y = np.asarray(thetas, dtype=float)
    w = np.asarray(covs, dtype=float)
    if y.ndim != 2 or w.shape != (*y.shape, y.shape[1]) or y.shape[1] != len(names):
        raise OdokitInputError(
            f"Expected `thetas` of shape (m, {len(names)}) and `covs` of shape (m, "
            f"{len(names)}, {len(names)}), got {y.shape} and {w.shape}"
        )
    m = y.shape[0]
    if m < 2:
        raise OdokitInputError(
            f"Expected at least 2 sets to estimate a between-set spread, got {m}"
        )
    if not (0.0 < alpha < 1.0):
        raise OdokitInputError(f"Expected `alpha` in (0, 1), got {alpha!r}")
    mean = y.mean(axis=0)
    q = np.cov(y.T, ddof=1).reshape(len(names), len(names))  # derivation 3
    lam, vec = np.linalg.eigh(q - w.mean(axis=0))
    sigma_b = (vec * np.clip(lam, 0.0, None)) @ vec.T
    sigma_b = 0.5 * (sigma_b + sigma_b.T)
    info = np.array([np.linalg.pinv(wi) for wi in w])  # derivation 5: A_i
    tot = np.linalg.pinv(info.sum(axis=0))
    v = np.zeros_like(sigma_b)
    for wi, ii in zip(w, info, strict=True):
        a = tot @ ii
        v += a @ (sigma_b + wi) @ a.T
    v = 0.5 * (v + v.T)
    tq = float(t.ppf(1.0 - 0.5 * alpha, m - 1))
    intervals = {}
    for j, n in enumerate(names):
        se = math.sqrt(q[j, j] / m)
        intervals[n] = {
            "sd": _q_profile(y[:, j], w[:, j, j], alpha),  # derivation 4
            "mean": (float(mean[j]), float(mean[j] - tq * se), float(mean[j] + tq * se)),
        }
    return mean, sigma_b, v, intervals


def _given_calibrations(
    calibrations: Mapping[str, TrajectoryCalibration] | None,
    runs_by_set: Mapping[str, Sequence[RunWithTruth]],
) -> Mapping[str, TrajectoryCalibration]:
    """``calibrations`` checked: a TrajectoryCalibration for every set (none: empty)."""
    if calibrations is None:
        return {}
    if (
        not isinstance(calibrations, Mapping)
        or set(calibrations) != set(runs_by_set)
        or not all(isinstance(c, TrajectoryCalibration) for c in calibrations.values())
    ):
        raise OdokitInputError(
            "Expected `calibrations` to map every set of `runs_by_set` to its "
            f"TrajectoryCalibration, got {type(calibrations).__name__}"
        )
    return calibrations


def fit_between_sets(
    runs_by_set: Mapping[str, Sequence[RunWithTruth]],
    robot: DiffDrive,
    *,
    window: int | None = 40,
    alpha: float = 0.05,
    calibrations: Mapping[str, TrajectoryCalibration] | None = None,
    **calibrate_options: object,
) -> BetweenSets:
    """Per-set trajectory calibrations and their between-set spread (module docstring).

    Parameters
    ----------
    runs_by_set : mapping of str to sequence of RunWithTruth
        Each recording set's runs with ground truth (clock-aligned, as given to
        :func:`~odokit.calibration.trajectory.calibrate_trajectory`); at least 2 sets.
    robot : DiffDrive
        The calibrated robot the uncertainty is for (the pooled calibration on all these
        runs); the per-set geometries are relative to it.
    window : int or None
        Samples per window of the per-set calibrations (as ``calibrate_trajectory``).
    alpha : float
        ``1 - alpha`` intervals.
    calibrations : mapping of str to TrajectoryCalibration, optional
        Each set's own trajectory calibration, when the caller has it (a key for every set
        of ``runs_by_set``): :func:`~odokit.calibration.robot.calibrate_robot` computes
        them once, from the nominal robot, for the whole fit and every fold of its
        cross-validation. Default: computed here on each set's runs, starting from
        ``robot``.
    **calibrate_options
        Passed to ``calibrate_trajectory`` (``k``, ``gt_sigma``, ...).

    Returns
    -------
    BetweenSets
        ``.uncertainty()`` is the robot's SystematicUncertainty on a new set.

    Raises
    ------
    OdokitInputError
        Fewer than 2 sets that determine every parameter, or bad input (naming it).
    """
    if not isinstance(runs_by_set, Mapping) or not runs_by_set:
        raise OdokitInputError(
            "Expected `runs_by_set` to map set names to their runs (at least 2 sets), got "
            f"{type(runs_by_set).__name__}"
        )
    rb = check_robot(robot)
    given = _given_calibrations(calibrations, runs_by_set)
    sets, excluded = [], []
    for name, runs in runs_by_set.items():
        if name in given:
            cal = given[name]
        else:
            cal = calibrate_trajectory(list(runs), rb, window=window, **calibrate_options)  # type: ignore[arg-type]
        if not all(cal.determined.values()):
            excluded.append(str(name))
            continue
        theta, cov = _relative(cal, rb)  # derivation 1
        sets.append(SetEstimate(str(name), theta, cov, len(runs), cal))
    if len(sets) < 2:
        raise OdokitInputError(
            f"Expected at least 2 sets in `runs_by_set` whose runs determine every parameter, "
            f"got {len(sets)} (left out: {excluded})"
        )
    mean, sigma_b, v, intervals = between_set_moments(
        [s.theta for s in sets], [s.cov for s in sets], alpha=alpha
    )
    return BetweenSets(
        UNCERTAIN_PARAMETERS, tuple(sets), mean, sigma_b, v, intervals, alpha, tuple(excluded)
    )


def set_calibrations(
    runs_by_set: Mapping[str, Sequence[RunWithTruth]], nominal: DiffDrive, *, window: int | None
) -> dict[str, TrajectoryCalibration]:
    """Each set's trajectory calibration on its runs alone, from ``nominal`` (derivation 1),
    once for a whole calibration and every fold of its cross-validation; a set whose runs
    cannot be calibrated is absent (:func:`systematic_term` leaves it out), runs not of this
    robot (:class:`~odokit.errors.ImplausibleInputError`) are refused."""
    out = {}
    for name, runs in runs_by_set.items():
        try:
            out[name] = calibrate_trajectory(list(runs), nominal, window=window)
        except OdokitInputError as exc:
            if isinstance(exc, ImplausibleInputError):
                raise
    return out


@dataclass(frozen=True)
class SystematicTerm:
    """A calibration's between-set term: its ``uncertainty`` (None: none), a ``note`` (which
    sets it came from, or why there is none) and ``sets``, how many (0: none)."""

    uncertainty: SystematicUncertainty | None
    note: str
    sets: int


def systematic_term(
    runs_by_set: Mapping[str, Sequence[RunWithTruth]],
    robot: DiffDrive,
    calibrations: Mapping[str, TrajectoryCalibration],
    *,
    window: int | None,
) -> SystematicTerm:
    """:func:`fit_between_sets` on the sets of ``runs_by_set`` that ``calibrations`` holds
    (:func:`set_calibrations`), or why there is no term: fewer than 2 sets whose runs
    determine the geometry on their own."""
    if len(runs_by_set) < 2:
        return SystematicTerm(None, "one recording set: no between-set term", 0)
    usable = {n: r for n, r in runs_by_set.items() if n in calibrations}
    lost = len(runs_by_set) - len(usable)
    determined = sum(all(calibrations[n].determined.values()) for n in usable)
    if determined < 2:
        note = (
            f"no between-set term: {determined} of {len(runs_by_set)} recording sets "
            "determine the geometry on their own, 2 needed"
        )
        return SystematicTerm(None, note, 0)
    given = {n: calibrations[n] for n in usable}
    bs = fit_between_sets(usable, robot, window=window, calibrations=given)
    out = len(bs.excluded) + lost
    left = f" ({out} left out: their runs do not determine the geometry)" if out else ""
    return SystematicTerm(bs.uncertainty(), f"from {bs.m} sets{left}", bs.m)

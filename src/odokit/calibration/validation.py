"""Is a robot's covariance honest on runs with ground truth? The scores of ``odokit validate``.

For each run (encoder ticks with ground truth, GT): the run's clock offset between GT and
encoders is estimated from its own headings and removed
(:func:`odokit.calibration.clock.estimate_clock`, :func:`~odokit.calibration.clock.align_run`;
no error-model parameter is involved), the run is dead-reckoned with the robot's geometry and
error model, and the end pose error ``e`` (GT minus odometry, heading wrapped) is scored by

    NEES = e^T (P_end + S_gt + s_tau^2 g g^T)^-1 e,

``P_end`` the predicted covariance at the end, ``S_gt = N + Phi N Phi^T`` the GT's own noise
at the end and at the origin it is relative to (``N = diag(s_x^2, s_y^2, s_th^2)``,
``Phi = Phi(end, 0)`` Kelly's transition matrix; :func:`odokit.core.stats.ground_truth_cov`),
and the last term the uncertainty of the estimated start-clock offset (``s_tau`` its
standard error, ``g = Phi m_0`` with ``m_0`` the GT velocity at the start,
:func:`odokit.calibration.runs.start_velocity`: a start offset ``tau`` moves the origin by
``m_0 tau``; a run whose
own data do not determine its offset gets the rms of the offsets determined in the same call,
or 0.1 s if none was). An honest
covariance gives NEES ~ chi2(3): mean 3, 95 % of runs inside ``chi2_3(0.95)``.

The GT tracks a marker, not the axle centre: a marker at ``l`` (robot frame) adds
``(R(theta_end) - I) l`` to the end position error, felt only by runs that end turned from
their start heading (a turn on the spot: ``-2 l`` after half a turn). Like the clock, it is a
property of the GT rig, not of the robot, and changes when the markers are moved; it is
estimated from the scored runs themselves (one marker setup per call; GLS, 2 numbers),
removed, and its estimation error added to each run's covariance (``lever_arm=False`` to
leave it in).

With ``fix_every`` the same runs go through the EKF (:func:`odokit.core.ekf.run_with_fixes`)
with GT pose fixes every ``fix_every`` seconds, noise of ``fix_sigma`` added (seeded) and
declared; the NEES of every sample from the first fix on is scored against the filter's
covariance plus ``N``.

Run kinds: :func:`odokit.calibration.runs.run_kind`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from odokit.calibration.clock import ClockFit, align_run, estimate_clocks
from odokit.calibration.lever_arm import lever_arm_gls, lever_columns
from odokit.calibration.runs import (
    RunWithTruth,
    as_gt_sigma,
    check_robot,
    check_runs,
    start_velocity,
    wheel_distances,
)
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.ekf import Fix, run_with_fixes
from odokit.core.error_model import ErrorModel, WheelNoise
from odokit.core.kelly import transition_matrix
from odokit.core.robot import DiffDrive
from odokit.core.stats import CHI2_3DOF_95, GROUND_TRUTH_SIGMA, ground_truth_cov, nees, wrap_angle
from odokit.core.systematic_uncertainty import SystematicUncertainty
from odokit.errors import OdokitInputError

__all__ = [
    "KindScore",
    "RunScore",
    "Validation",
    "validate",
]

FIX_SIGMA = (0.01, 0.01, 0.02)  # m, m, rad: the fixes' noise of issue 12
# the largest start-clock uncertainty read, s: a minute is no alignment at all (beyond,
# its square times the start velocity overflows)
MAX_CLOCK_SD = 60.0


@dataclass(frozen=True)
class RunScore:
    """One run's scores (errors in m and rad; clock offset and its se in s)."""

    name: str
    group: str
    kind: str
    nees: float
    inside: bool
    position_error: float
    heading_error: float
    clock_offset: float
    clock_offset_se: float
    clock_rate: float
    ekf_nees_mean: float | None = None
    ekf_inside: float | None = None
    ekf_samples: int = 0
    error: tuple[float, ...] = ()  # end error (x, y, heading)
    cov: tuple[tuple[float, ...], ...] = ()  # the covariance it was scored against, 3 x 3


@dataclass(frozen=True)
class KindScore:
    """Scores pooled over the runs of one kind (``inside`` a share, its binomial se)."""

    kind: str
    runs: int
    inside: float
    inside_se: float
    nees_mean: float
    nees_median: float
    rms_position: float
    rms_heading: float
    ekf_nees_mean: float | None
    ekf_inside: float | None
    ekf_samples: int
    # rms of each end-error component over its predicted sd (x, y, heading): ~1 if honest,
    # which says whether position or heading is at fault when the NEES is not
    whitened_rms: tuple[float, float, float] = (math.nan, math.nan, math.nan)


@dataclass(frozen=True)
class Validation:
    """Per-run and per-kind scores of one robot model on runs with ground truth."""

    runs: tuple[RunScore, ...]
    kinds: tuple[KindScore, ...]
    pooled: KindScore
    settings: dict[str, object]

    def as_dict(self) -> dict[str, object]:
        """Plain values, a non-finite number (a clock offset no run determined: infinite
        standard error) as None, so that the dictionary is valid JSON."""
        out: dict[str, object] = _finite_or_none(
            {
                "settings": self.settings,
                "kinds": [asdict(k) for k in self.kinds],
                "pooled": asdict(self.pooled),
                "runs": [asdict(r) for r in self.runs],
            }
        )
        return out


def _finite_or_none(v: Any) -> Any:
    """``v`` with every non-finite float None (JSON has no inf or nan)."""
    if isinstance(v, dict):
        return {k: _finite_or_none(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite_or_none(x) for x in v]
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _end_score(
    run: RunWithTruth,
    robot: DiffDrive,
    noise: WheelNoise | ErrorModel,
    gt_sigma: np.ndarray,
    offset_se: float,
    systematic: SystematicUncertainty | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    dl, dr = wheel_distances(run, robot)
    r = dead_reckon(dl, dr, robot.wheel_base, noise=noise, systematic=systematic)
    poses = r.poses
    e = run.gt[-1] - poses[-1]
    e[2] = wrap_angle(e[2])
    phi = transition_matrix(poses[-1], poses[0])
    g = phi @ start_velocity(run)
    c = r.covs[-1] + ground_truth_cov(gt_sigma, poses[-1], poses[0]) + offset_se**2 * np.outer(g, g)
    return e, c


def _ekf_score(
    run: RunWithTruth,
    robot: DiffDrive,
    noise: WheelNoise | ErrorModel,
    gt_sigma: np.ndarray,
    fix_every: float | None,
    fix_sigma: np.ndarray,
    rng: np.random.Generator,
    systematic: SystematicUncertainty | None = None,
) -> np.ndarray:
    if not fix_every:  # no EKF asked for
        return np.zeros(0)
    dt = np.diff(run.t)
    every = max(1, round(fix_every / float(np.median(dt))))
    fixes = []
    for k in range(every, run.t.shape[0], every):
        z = run.gt[k] + rng.normal(0.0, fix_sigma)
        fixes.append((k, Fix(float(run.t[k]), z, np.diag(fix_sigma**2))))
    if not fixes:  # the run ends before its first fix
        return np.zeros(0)
    dl, dr = wheel_distances(run, robot)
    out = run_with_fixes(  # the consider filter when the robot carries [systematic]
        dl, dr, dt, robot, fixes, noise=noise, cov0=np.diag(fix_sigma**2), systematic=systematic
    )
    first = fixes[0][0]
    e = run.gt[first:] - out.poses[first:]
    e[:, 2] = wrap_angle(e[:, 2])
    return np.asarray(nees(e, out.covs[first:] + ground_truth_cov(gt_sigma)))


def _check_fix_every(fix_every: float | None, runs: Sequence[RunWithTruth]) -> None:
    """``fix_every`` from the runs' sample interval to below the longest run: a shorter one
    was the interval silently, a longer one left every run unfiltered without a word."""
    if fix_every is None:
        return
    step = min(float(np.median(np.diff(r.t))) for r in runs)
    longest = max(float(r.t[-1] - r.t[0]) for r in runs)
    ok = isinstance(fix_every, numbers.Real) and not isinstance(fix_every, bool)
    if not (ok and step * (1 - 1e-6) <= float(fix_every) < longest):
        raise OdokitInputError(
            f"Expected `fix_every` from the sample interval ({step:.4g} s) to below the "
            f"longest run ({longest:.4g} s), got {fix_every!r}"
        )


def _undetermined_se(clocks: Sequence[ClockFit]) -> float:
    """The start-clock uncertainty of a run whose offset its own data do not determine:
    the spread (rms about zero) of the offsets that were determined, or 0.1 s if none."""
    offs = np.array([c.offset for c in clocks if math.isfinite(c.offset_se)])
    return float(np.sqrt(np.mean(offs**2))) if offs.size else 0.1


def _pool(kind: str, scores: Sequence[RunScore], ekf: Sequence[np.ndarray]) -> KindScore:
    v = np.array([s.nees for s in scores])
    n = v.size
    share = float(np.mean(v <= CHI2_3DOF_95))
    pos = np.array([s.position_error for s in scores])
    head = np.array([s.heading_error for s in scores])
    allekf = np.concatenate(list(ekf)) if ekf else np.zeros(0)
    e = np.array([s.error for s in scores])
    sd = np.sqrt(np.array([np.diag(s.cov) for s in scores]))
    z = np.sqrt(np.mean((e / sd) ** 2, axis=0))
    return KindScore(
        kind,
        n,
        share,
        math.sqrt(max(share * (1.0 - share), 0.25 / n) / n),  # binomial se, floored at p=1/2n
        float(v.mean()),
        float(np.median(v)),
        float(np.sqrt(np.mean(pos**2))),
        float(np.sqrt(np.mean(head**2))),
        float(allekf.mean()) if allekf.size else None,
        float(np.mean(allekf <= CHI2_3DOF_95)) if allekf.size else None,
        int(allekf.size),
        (float(z[0]), float(z[1]), float(z[2])),
    )


def _check(
    runs: Sequence[RunWithTruth], robot: DiffDrive, kinds: Sequence[str], groups: Sequence[str]
) -> None:
    if len(runs) == 0:
        raise OdokitInputError("Expected at least one run in `runs`, got none")
    # before the clocks' fits: a ground truth far beyond a floor, or not these wheels'
    check_runs(runs, robot=check_robot(robot))
    for name, v in (("kinds", kinds), ("groups", groups)):
        if len(v) != len(runs):
            raise OdokitInputError(
                f"Expected `{name}` to have one entry per run ({len(runs)}), got {len(v)}"
            )


def validate(
    runs: Sequence[RunWithTruth],
    kinds: Sequence[str],
    groups: Sequence[str],
    robot: DiffDrive,
    noise: WheelNoise | ErrorModel,
    *,
    gt_sigma: tuple[float, float, float] | None = None,
    fix_every: float | None = None,
    fix_sigma: tuple[float, float, float] = FIX_SIGMA,
    start_clock_sd: float | None = None,
    lever_arm: bool = True,
    clocks: Sequence[ClockFit] | None = None,
    seed: int = 12,
    systematic: SystematicUncertainty | None = None,
) -> Validation:
    """Score ``robot`` with ``noise`` on ``runs`` (module docstring): per run and per kind.

    Parameters
    ----------
    runs : sequence of RunWithTruth
        Runs with ground truth (``t``, ``gt``, ``ticks_left``, ``ticks_right``).
    kinds, groups : sequence of str
        Each run's kind (see :func:`run_kind`) and group (its set), for the tables.
    robot : DiffDrive
        The geometry (calibrated).
    noise : WheelNoise or ErrorModel
        The robot's error model (``WheelNoise`` or ``WheelNoise + SlipNoise``).
    gt_sigma : (float, float, float), optional
        The GT's noise, standard deviations of x, y (m) and heading (rad), each > 0;
        default the bundled data's ``GROUND_TRUTH_SIGMA`` (1 mm, 1 mm, 2 mrad).
    fix_every : float, optional
        Also score the EKF with GT fixes every ``fix_every`` seconds.
    fix_sigma : (float, float, float)
        The fixes' noise (m, m, rad), added and declared.
    start_clock_sd : float, optional
        The start-clock uncertainty ``s_tau`` (s) after alignment, the same for every run
        whose offset was determined (e.g. the residual start-clock spread ``tau`` a
        :func:`~odokit.calibration.error_fit.fit_error_model` estimated on calibration
        runs); default each run's own alignment standard error.
    lever_arm : bool
        Estimate the GT marker's lever arm from the axle centre (one for all ``runs``: one
        marker setup) by GLS and remove it, its estimation error added to each covariance
        (:func:`lever_arm_gls`); a property of the GT rig, not of the robot, like the clock.
        Only runs that end turned from their start heading (turns on the spot) feel it.
    clocks : sequence of ClockFit, optional
        The runs' clocks, if already estimated (:func:`~odokit.calibration.clock.
        estimate_clock` with this ``robot``); default estimated here.
    seed : int
        Seed of the fixes' noise.
    systematic : SystematicUncertainty, optional
        The calibrated parameters' own uncertainty, added to every end covariance
        (``S Sigma_p S^T``, :mod:`odokit.core.systematic_uncertainty`) and, through the
        consider filter (Sigma_p never updated by a fix), to every EKF covariance.
    """
    _check(runs, robot, kinds, groups)
    if clocks is not None and len(clocks) != len(runs):
        raise OdokitInputError(
            f"Expected `clocks` to have one entry per run ({len(runs)}), got {len(clocks)}"
        )
    sg = as_gt_sigma(GROUND_TRUTH_SIGMA if gt_sigma is None else gt_sigma)
    if start_clock_sd is not None and not (
        math.isfinite(start_clock_sd) and 0.0 <= start_clock_sd <= MAX_CLOCK_SD
    ):
        raise OdokitInputError(
            f"Expected `start_clock_sd` in 0..{MAX_CLOCK_SD:g} s, got {start_clock_sd!r}"
        )
    fs = as_gt_sigma(fix_sigma, "fix_sigma", positive=True)
    _check_fix_every(fix_every, runs)
    if clocks is None:
        clocks = estimate_clocks(runs, robot)
    fallback = _undetermined_se(clocks)
    aligned, errors, covs = [], [], []
    for run, clock in zip(runs, clocks, strict=True):
        aligned.append(align_run(run, clock))
        se = clock.offset_se if start_clock_sd is None else start_clock_sd
        e, c = _end_score(
            aligned[-1],
            robot,
            noise,
            sg,
            se if math.isfinite(clock.offset_se) else fallback,
            systematic,
        )
        errors.append(e)
        covs.append(c)
    lever, lever_cov = np.zeros(2), np.zeros((2, 2))
    if lever_arm:
        cols = [lever_columns(float(a.gt[-1, 2])) for a in aligned]
        lever, lever_cov = lever_arm_gls(errors, covs, cols)
        errors = [e - x @ lever for e, x in zip(errors, cols, strict=True)]
        covs = [c + x @ lever_cov @ x.T for c, x in zip(covs, cols, strict=True)]
    rng = np.random.default_rng(seed)
    ekf = [_ekf_score(a, robot, noise, sg, fix_every, fs, rng, systematic) for a in aligned]
    scores = [
        _run_score(r, k, g, clock, e, c, ev)
        for r, k, g, clock, e, c, ev in zip(
            runs, kinds, groups, clocks, errors, covs, ekf, strict=True
        )
    ]
    settings: dict[str, object] = {
        "gt_sigma": sg.tolist(),
        "fix_every": fix_every,
        "fix_sigma": fs.tolist(),
        "seed": seed,
        "start_clock_sd": start_clock_sd,
        "lever_arm": lever.tolist() if lever_arm else None,
        "lever_arm_sd": np.sqrt(np.diag(lever_cov)).tolist() if lever_arm else None,
        "noise": noise.parameters(),
        "wheel_base": robot.wheel_base,
        "systematic": None if systematic is None else systematic.as_dict(),
    }
    return Validation(tuple(scores), _per_kind(scores, ekf), _pool("all", scores, ekf), settings)


def _run_score(
    run: RunWithTruth,
    kind: str,
    group: str,
    clock: ClockFit,
    e: np.ndarray,
    c: np.ndarray,
    ev: np.ndarray,
) -> RunScore:
    v = float(nees(e[None], c[None])[0])
    return RunScore(
        str(getattr(run, "name", "")),
        group,
        kind,
        v,
        bool(v <= CHI2_3DOF_95),
        float(math.hypot(e[0], e[1])),
        float(e[2]),
        clock.offset,
        clock.offset_se,
        clock.rate,
        float(ev.mean()) if ev.size else None,
        float(np.mean(ev <= CHI2_3DOF_95)) if ev.size else None,
        int(ev.size),
        tuple(float(x) for x in e),
        tuple(tuple(float(x) for x in row) for row in c),
    )


def _per_kind(scores: Sequence[RunScore], ekf: Sequence[np.ndarray]) -> tuple[KindScore, ...]:
    kinds = [s.kind for s in scores]
    order: list[str] = [k for k in ("square", "circular", "line", "turn") if k in kinds]
    order += sorted(set(kinds) - set(order))
    return tuple(
        _pool(
            k,
            [s for s in scores if s.kind == k],
            [x for s, x in zip(scores, ekf, strict=True) if s.kind == k],
        )
        for k in order
    )

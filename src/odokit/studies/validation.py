"""Is a robot's covariance honest on runs with ground truth? The scores of ``odokit validate``.

For each run (encoder ticks with ground truth, GT): the run's clock offset between GT and
encoders is estimated from its own headings and removed
(:func:`odokit.calibration.clock.estimate_clock`, :func:`~odokit.calibration.clock.align_run`;
no error-model parameter is involved), the run is dead-reckoned with the robot's geometry and
error model, and the end pose error ``e`` (GT minus odometry, heading wrapped) is scored by

    NEES = e^T (P_end + S_gt + s_tau^2 g g^T)^-1 e,

``P_end`` the predicted covariance at the end, ``S_gt = N + Phi N Phi^T`` the GT's own noise
at the end and at the origin it is relative to (``N = diag(s_xy^2, s_xy^2, s_th^2)``,
``Phi = Phi(end, 0)`` Kelly's transition matrix), and the last term the uncertainty of the
estimated start-clock offset (``s_tau`` its standard error, ``g = Phi m_0`` with ``m_0`` the
GT velocity at the start: a start offset ``tau`` moves the origin by ``m_0 tau``; a run whose
own data do not determine its offset gets the rms of the offsets determined in the same call,
or 0.1 s if none was). An honest
covariance gives NEES ~ chi2(3): mean 3, 95 % of runs inside ``chi2_3(0.95)``.

With ``fix_every`` the same runs go through the EKF (:func:`odokit.core.ekf.run_with_fixes`)
with GT pose fixes every ``fix_every`` seconds, noise of ``fix_sigma`` added (seeded) and
declared; the NEES of every sample from the first fix on is scored against the filter's
covariance plus ``N``.

Run kinds: the set's kind (``square``, ``circular``), and for ``ivanjko`` sets ``line`` or
``turn`` (a run whose net GT heading change exceeds pi/2 is a turn on the spot).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from odokit.calibration.clock import ClockFit, align_run, estimate_clock
from odokit.calibration.runs import GROUND_TRUTH_SIGMA, RunWithTruth, wheel_distances
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.ekf import Fix, run_with_fixes
from odokit.core.error_model import ErrorModel, WheelNoise
from odokit.core.kelly import transition_matrix
from odokit.core.robot import DiffDrive
from odokit.core.stats import CHI2_3DOF_95, nees, wrap_angle
from odokit.errors import OdokitInputError

__all__ = ["KindScore", "RunScore", "Validation", "run_kind", "validate"]

FIX_SIGMA = (0.01, 0.01, 0.02)  # m, m, rad: the fixes' noise of issue 12
START_WINDOW = 2  # samples over which the GT start velocity m_0 is measured (0.1 s here)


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


@dataclass(frozen=True)
class Validation:
    """Per-run and per-kind scores of one robot model on runs with ground truth."""

    runs: tuple[RunScore, ...]
    kinds: tuple[KindScore, ...]
    pooled: KindScore
    settings: dict[str, object]

    def as_dict(self) -> dict[str, object]:
        return {
            "settings": self.settings,
            "kinds": [asdict(k) for k in self.kinds],
            "pooled": asdict(self.pooled),
            "runs": [asdict(r) for r in self.runs],
        }


def run_kind(set_kind: str, run: RunWithTruth) -> str:
    """``square``/``circular`` as the set's kind; an ivanjko run is a ``line`` or a ``turn``."""
    if set_kind != "ivanjko":
        return set_kind
    return "turn" if abs(float(run.gt[-1, 2])) > 0.5 * math.pi else "line"


def _gt_cov(end: np.ndarray, start: np.ndarray, gt_sigma: np.ndarray) -> np.ndarray:
    n = np.diag([gt_sigma[0] ** 2, gt_sigma[0] ** 2, gt_sigma[1] ** 2])
    phi = transition_matrix(end, start)
    return np.asarray(n + phi @ n @ phi.T)


def _start_velocity(run: RunWithTruth) -> np.ndarray:
    k = min(START_WINDOW, run.t.shape[0] - 1)
    return np.asarray((run.gt[k] - run.gt[0]) / (run.t[k] - run.t[0]), dtype=float)


def _end_score(
    run: RunWithTruth,
    robot: DiffDrive,
    noise: WheelNoise | ErrorModel,
    gt_sigma: np.ndarray,
    offset_se: float,
) -> tuple[float, np.ndarray, np.ndarray]:
    dl, dr = wheel_distances(run, robot)
    r = dead_reckon(dl, dr, robot.wheel_base, noise=noise)
    poses = r.poses
    e = run.gt[-1] - poses[-1]
    e[2] = wrap_angle(e[2])
    phi = transition_matrix(poses[-1], poses[0])
    g = phi @ _start_velocity(run)
    c = r.covs[-1] + _gt_cov(poses[-1], poses[0], gt_sigma) + offset_se**2 * np.outer(g, g)
    return float(nees(e[None], c[None])[0]), e, c


def _ekf_score(
    run: RunWithTruth,
    robot: DiffDrive,
    noise: WheelNoise | ErrorModel,
    gt_sigma: np.ndarray,
    fix_every: float,
    fix_sigma: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    dt = np.diff(run.t)
    every = max(1, round(fix_every / float(np.median(dt))))
    fixes = []
    for k in range(every, run.t.shape[0], every):
        z = run.gt[k] + rng.normal(0.0, fix_sigma)
        fixes.append((k, Fix(float(run.t[k]), z, np.diag(fix_sigma**2))))
    if not fixes:
        return np.zeros(0)
    dl, dr = wheel_distances(run, robot)
    out = run_with_fixes(dl, dr, dt, robot, fixes, noise=noise, cov0=np.diag(fix_sigma**2))
    first = fixes[0][0]
    e = run.gt[first:] - out.poses[first:]
    e[:, 2] = wrap_angle(e[:, 2])
    n = np.diag([gt_sigma[0] ** 2, gt_sigma[0] ** 2, gt_sigma[1] ** 2])
    return np.asarray(nees(e, out.covs[first:] + n))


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
    )


def _check(runs: Sequence[RunWithTruth], kinds: Sequence[str], groups: Sequence[str]) -> None:
    if len(runs) == 0:
        raise OdokitInputError("Expected at least one run in `runs`, got none")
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
    gt_sigma: tuple[float, float] | None = None,
    fix_every: float | None = None,
    fix_sigma: tuple[float, float, float] = FIX_SIGMA,
    seed: int = 12,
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
    gt_sigma : (float, float), optional
        The GT's noise, position (m) and heading (rad); default the bundled data's
        ``GROUND_TRUTH_SIGMA`` (1 mm, 2 mrad).
    fix_every : float, optional
        Also score the EKF with GT fixes every ``fix_every`` seconds.
    fix_sigma : (float, float, float)
        The fixes' noise (m, m, rad), added and declared.
    seed : int
        Seed of the fixes' noise.
    """
    _check(runs, kinds, groups)
    sg = np.asarray(gt_sigma if gt_sigma is not None else GROUND_TRUTH_SIGMA[1:], dtype=float)
    fs = np.asarray(fix_sigma, dtype=float)
    rng = np.random.default_rng(seed)
    scores: list[RunScore] = []
    ekf: list[np.ndarray] = []
    clocks = [estimate_clock(run, robot) for run in runs]
    fallback = _undetermined_se(clocks)
    for run, kind, group, clock in zip(runs, kinds, groups, clocks, strict=True):
        aligned = align_run(run, clock)
        se = clock.offset_se if math.isfinite(clock.offset_se) else fallback
        v, e, c = _end_score(aligned, robot, noise, sg, se)
        ev = np.zeros(0)
        if fix_every is not None:
            ev = _ekf_score(aligned, robot, noise, sg, fix_every, fs, rng)
        ekf.append(ev)
        scores.append(
            RunScore(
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
        )
    order = [k for k in ("square", "circular", "line", "turn") if k in kinds]
    order += sorted(set(kinds) - set(order))
    per_kind = tuple(
        _pool(
            k,
            [s for s in scores if s.kind == k],
            [x for s, x in zip(scores, ekf, strict=True) if s.kind == k],
        )
        for k in order
    )
    settings: dict[str, object] = {
        "gt_sigma": sg.tolist(),
        "fix_every": fix_every,
        "fix_sigma": fs.tolist(),
        "seed": seed,
        "noise": noise.parameters(),
        "wheel_base": robot.wheel_base,
    }
    return Validation(tuple(scores), per_kind, _pool("all", scores, ekf), settings)

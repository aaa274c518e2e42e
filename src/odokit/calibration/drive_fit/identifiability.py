"""Do the runs determine a drive's calibration? The fit's own judgement (derivation 10 of
:mod:`odokit.calibration.drive_fit`), in this order, the first failure the reason:

1. **Rank**: every direction of the systematic parameters reached by the windows'
   information (singular values of the whitened, column-scaled Jacobian above ``1e-9`` of
   the largest); a parameter with a share above 0.1 in a direction it does not reach is
   not determined at all.
2. **Each parameter's interval**: a parameter whose nominal value (the drive the fit
   starts from) is not 0 and whose 95 % half-width exceeds :data:`MAX_PARAMETER_HALF_WIDTH`
   of that value (the runs barely see it).
3. **Each noise field's interval bounded**: a profile interval with no upper end (a
   lower end at 0 is allowed: a variance may be consistent with nothing).
4. **The noise on representative motions**, as :mod:`odokit.calibration.error_fit
   .identifiability` asks of the differential drive: the predicted end-pose variance
   ``s_c = sum_j v_j u_jc`` of each component and its standard error
   ``sqrt(u_c^T Cov(v) u_c)``, relative half-width ``1.96 se / s_c`` at most
   :data:`~odokit.calibration.error_fit.identifiability.MAX_RELATIVE_HALF_WIDTH` = 1 (the
   variance told from nothing); a direction the information does not reach is infinitely
   wide. Components no fitted field moves are not judged.

A parameter whose nominal value is 0 (an offset, a bias) has no size for check 2 to judge
its interval against: only check 1 judges it. Its uncertainty enters the predicted
covariance through :func:`odokit.core.drives.propagate`'s ``parameter_cov``; how far it
moves each representative motion's end, in standard deviations of the noise there, is
reported (:attr:`MotionCheck.zero_ratios`), as is all parameters' share
(:attr:`MotionCheck.systematic_ratio`), not judged.

The representative motions are the robot's: ``motions`` given by the caller, or the
drive's own example path (:meth:`~odokit.core.drives.base.Drive.example_readings`) cut into
pieces of :data:`PIECE_SAMPLES` samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from odokit.calibration.drive_fit._terms import NoiseTerms
from odokit.calibration.drive_fit._windows import relative_motion, term_window_covs
from odokit.calibration.drive_fit.noise import DriveNoiseFit
from odokit.calibration.drive_fit.systematic import Z95, DriveSystematicFit
from odokit.calibration.error_fit.identifiability import MAX_RELATIVE_HALF_WIDTH
from odokit.core.checks import FloatArray
from odokit.core.drives.base import Drive, as_durations, as_readings
from odokit.errors import OdokitInputError

__all__ = [
    "MAX_PARAMETER_HALF_WIDTH",
    "MAX_RELATIVE_HALF_WIDTH",
    "PIECE_SAMPLES",
    "MotionCheck",
    "Verdict",
    "judge_drive_fit",
    "motion_checks",
    "representative_motions",
]

MAX_PARAMETER_HALF_WIDTH = 0.5
PIECE_SAMPLES = 100
COMPONENTS = ("forward", "lateral", "heading")
Motion = tuple[FloatArray, FloatArray | None]
Path = tuple[FloatArray, FloatArray | None, np.ndarray]  # readings, dt, piece bounds


@dataclass(frozen=True)
class MotionCheck:
    """One component of one representative motion: its relative pose ``motion`` (forward
    m, lateral m, turn rad), the noise's predicted ``variance`` there, the relative
    ``half_width`` of that variance's 95 % interval (inf: not reached), and
    ``systematic_ratio``, the parameters' added standard deviation over the noise's, and
    ``zero_ratios`` the same of each parameter at 0 alone (by name)."""

    piece: int
    motion: tuple[float, float, float]
    component: str
    variance: float
    half_width: float
    systematic_ratio: float
    zero_ratios: tuple[tuple[str, float], ...]
    fields: tuple[str, ...]
    parameters: tuple[str, ...]


@dataclass(frozen=True)
class Verdict:
    """``determined``; when not, ``reason`` (one line: what, and what to record) and
    ``names`` (the parameters or fields concerned); ``fatal`` when no conservative result
    can stand in (a parameter or a field with no bound at all)."""

    determined: bool
    reason: str
    names: tuple[str, ...]
    fatal: bool
    checks: tuple[MotionCheck, ...]


def representative_motions(
    drive: Drive, motions: Sequence[Motion] | None, piece: int = PIECE_SAMPLES
) -> list[Path]:
    """The motions judged, as paths cut into pieces: ``motions`` (readings, dt) as given
    (each one piece), or the drive's example path (seed 0) in pieces of ``piece`` samples."""
    if motions is not None:
        out = []
        for i, m in enumerate(motions):
            if not isinstance(m, tuple | list) or len(m) != 2:
                raise OdokitInputError(f"Expected `motions[{i}]` to be (readings, dt), got {m!r}")
            r = as_readings(drive, m[0], f"motions[{i}] readings")
            d = as_durations(drive, m[1], r.shape[0], f"motions[{i}] dt")
            out.append((r, d, np.array([0, r.shape[0]])))
        if not out:
            raise OdokitInputError("Expected `motions` to hold at least one motion, got none")
        return out
    try:
        r, dt = drive.example_readings(0)
    except OdokitInputError:
        raise OdokitInputError(
            f"Expected `motions` (the readings of the motions the robot will make): a "
            f"{drive.kind} drive has no example path to judge the calibration on"
        ) from None
    n = (r.shape[0] // piece) * piece
    return [(r[:n], dt[:n], np.arange(0, n + 1, piece))]


def _ranked(names: Sequence[str], share: FloatArray) -> tuple[str, ...]:
    return tuple(names[j] for j in np.argsort(-np.abs(share)) if share[j] != 0)


def motion_checks(
    drive: Drive,
    terms: NoiseTerms,
    noise: DriveNoiseFit,
    systematic: DriveSystematicFit,
    motions: Sequence[Path],
    zeros: tuple[str, ...] = (),
) -> tuple[MotionCheck, ...]:
    """Check 4 (module docstring) on every piece of every path and component, with the
    ratios reported; ``zeros`` the parameters whose nominal value is 0."""
    free = np.array([k in noise.fitted for k in terms.names])
    v = terms.to_variance(np.array([noise.estimates[k] for k in terms.names]))
    out: list[MotionCheck] = []
    piece = 0
    for r, dt, bounds in motions:
        rels, jacs = relative_motion(drive, r, dt, bounds)
        covs = term_window_covs(drive, r, dt, bounds, terms)[0]  # (J, W, 3, 3)
        for k in range(rels.shape[0]):
            piece += 1
            out += _piece_checks(
                drive, noise, systematic, free, v, rels[k], jacs[k], covs[:, k], piece - 1, zeros
            )
    return tuple(out)


def _piece_checks(
    drive: Drive,
    noise: DriveNoiseFit,
    systematic: DriveSystematicFit,
    free: np.ndarray,
    v: FloatArray,
    rel: FloatArray,
    jac: FloatArray,
    units: FloatArray,
    i: int,
    zeros: tuple[str, ...],
) -> list[MotionCheck]:
    out = []
    sys = jac @ systematic.cov @ jac.T
    for c, comp in enumerate(COMPONENTS):
        u = units[free, c, c]
        s = float(v @ units[:, c, c])
        if s <= 0.0 or not np.any(u > 0):
            continue
        reached = noise.unreached.size == 0 or bool(
            np.all(np.abs(noise.unreached.T @ u) <= 1e-6 * np.linalg.norm(u))
        )
        se = math.sqrt(max(float(u @ noise.variance_cov @ u), 0.0))
        hw = Z95 * se / s if reached else math.inf
        ratio = math.sqrt(max(float(sys[c, c]), 0.0) / s)
        zero = tuple(
            (k, abs(float(jac[c, j])) * math.sqrt(max(float(systematic.cov[j, j]), 0.0) / s))
            for j, k in enumerate(drive.parameters)
            if k in zeros
        )
        fields = _ranked(noise.fitted, u * (noise.variance_cov @ u))
        params = _ranked(drive.parameters, jac[c] * (systematic.cov @ jac[c]))
        motion = (float(rel[0]), float(rel[1]), float(rel[2]))
        out.append(MotionCheck(i, motion, comp, s, hw, ratio, zero, fields, params))
    return out


def describe(motion: tuple[float, float, float]) -> str:
    """A motion in words: ``1.20 m forward, 0.00 m sideways, turning +1.57 rad (left)``."""
    f, lat, turn = motion
    way = "straight" if abs(turn) < 0.05 else ("left" if turn > 0 else "right")
    return f"{f:.2f} m forward, {lat:.2f} m sideways, turning {turn:+.2f} rad ({way})"


def _exciting(drive: Drive, motions: Sequence[Path], names: Sequence[str]) -> str:
    """The representative motion whose end moves most per unit of the parameters."""
    best, where = -1.0, (0.0, 0.0, 0.0)
    cols = [drive.parameters.index(k) for k in names]
    for r, dt, bounds in motions:
        rel, jac = relative_motion(drive, r, dt, bounds)
        size = np.abs(jac[:, :, cols]).sum(axis=(1, 2))
        k = int(np.argmax(size))
        if size[k] > best:
            best, where = float(size[k]), (float(rel[k, 0]), float(rel[k, 1]), float(rel[k, 2]))
    return describe(where)


def judge_drive_fit(
    drive: Drive,
    systematic: DriveSystematicFit,
    noise: DriveNoiseFit,
    checks: tuple[MotionCheck, ...],
    motions: Sequence[Path],
) -> Verdict:
    """The decision (module docstring) on a fit and its motion checks; ``drive`` the
    nominal drive (check 2's scale)."""
    lost = sorted({k for d in systematic.undetermined for k, x in d.items() if abs(x) > 0.1})
    if lost:
        reason = (
            f"Expected `runs` to determine {', '.join(lost)} of the {drive.kind} drive: the "
            f"runs' windows do not move with {'it' if len(lost) == 1 else 'them'}; record "
            f"motions that excite {'it' if len(lost) == 1 else 'them'}, like "
            f"{_exciting(drive, motions, lost)}"
        )
        return Verdict(False, reason, tuple(lost), True, checks)
    values, sd = drive.parameter_values(), np.sqrt(np.diag(systematic.cov))
    wide = [
        (k, Z95 * e / abs(x))
        for k, x, e in zip(drive.parameters, values, sd, strict=True)
        if x != 0 and Z95 * e > MAX_PARAMETER_HALF_WIDTH * abs(x)
    ]
    if wide:
        k, hw = max(wide, key=lambda t: t[1])
        reason = (
            f"Expected `runs` to determine {k} of the {drive.kind} drive: it is known to "
            f"+-{100 * hw:.0f} % (95 %), more than +-{100 * MAX_PARAMETER_HALF_WIDTH:.0f} %; "
            f"record more motions like {_exciting(drive, motions, [k])}"
        )
        return Verdict(False, reason, (k,), False, checks)
    open_ = [k for k in noise.fitted if not math.isfinite(noise.intervals[k][1])]
    if open_:
        reason = (
            f"Expected `runs` to determine the noise's {', '.join(open_)}: no upper end to "
            f"the 95 % interval; record more motions of every kind the robot makes"
        )
        return Verdict(False, reason, tuple(open_), True, checks)
    return _judge_motions(checks)


def _judge_motions(checks: tuple[MotionCheck, ...]) -> Verdict:
    bad = [c for c in checks if not c.half_width <= MAX_RELATIVE_HALF_WIDTH]
    if bad:
        c = max(bad, key=lambda x: x.half_width)
        pct = "no bound" if not math.isfinite(c.half_width) else f"+-{100 * c.half_width:.0f} %"
        reason = (
            f"Expected `runs` to determine the {c.component} variance predicted after "
            f"{describe(c.motion)}: it is known to {pct} (95 %), more than "
            f"+-{100 * MAX_RELATIVE_HALF_WIDTH:.0f} % (through {', '.join(c.fields)}); "
            "record more motions like it"
        )
        return Verdict(False, reason, c.fields, False, checks)
    return Verdict(True, "", (), False, checks)

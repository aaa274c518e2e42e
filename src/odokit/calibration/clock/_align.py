"""Clock alignment: :func:`estimate_clock` and :func:`align_run` (conventions, model and
standard errors in :mod:`odokit.calibration.clock`)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from odokit.calibration.clock._fit import Channels, fit_channels, grid_offset, sandwich_se
from odokit.calibration.runs import RunWithTruth, check_gt_position, check_robot, run_label
from odokit.core.checks import FloatArray, as_finite, as_positive_scalar
from odokit.core.relative import relative_pose
from odokit.errors import OdokitInputError

__all__ = ["AlignedRun", "ClockFit", "align_run", "estimate_clock"]

_SCALE_SE = 0.05  # largest relative standard error of a channel's scale in a fit
_SCALES = (0.5, 2.0)  # plausible range of a channel's scale
_AUTO_RATE_SPAN = 30.0  # s, least duration of a run whose rate is fitted with rate=None


@dataclass(frozen=True)
class ClockFit:
    """Result of :func:`estimate_clock` (conventions in the module docstring).

    Attributes
    ----------
    offset, offset_se : float
        GT-to-encoder clock offset at the run's first sample and its standard error, s.
    rate, rate_se : float
        Clock-rate error and its standard error, dimensionless (``rate_se`` is 0 when
        the rate was not fitted).
    heading_scale : float
        Ratio of GT turning to odometry turning (a nuisance parameter; NaN when the run
        turns less than ``min_turn``, the failing value when the channel failed its scale
        check and was dropped).
    rms : float
        Root-mean-square residual of the windowed heading changes, rad (at offset 0 and
        scale 1 when the heading channel was not fitted).
    n : int
        Number of windows used.
    distance_scale : float
        Ratio of the GT's distance to the odometry's (NaN when the odometry's path is
        shorter than ``min_distance``, the failing value when the channel was dropped).
    distance_rms : float
        Root-mean-square residual of the windowed forward distances, m (at offset 0 and
        scale 1 when the distance channel was not fitted).
    """

    offset: float
    rate: float
    offset_se: float
    rate_se: float
    heading_scale: float
    rms: float
    n: int
    distance_scale: float = math.nan
    distance_rms: float = math.nan

    @property
    def determined(self) -> bool:
        """Whether the run determined the offset (a finite standard error)."""
        return math.isfinite(self.offset_se)

    def encoder_time(self, t_gt: ArrayLike, t0: float) -> FloatArray:
        """Encoder times of GT times ``t_gt`` (s), ``t0`` the run's first GT time."""
        t = np.asarray(t_gt, dtype=np.float64)
        out: FloatArray = t + self.offset + self.rate * (t - t0)
        return out

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dictionary (floats and an int)."""
        return asdict(self)


@dataclass(frozen=True)
class AlignedRun:
    """A run whose GT is resampled at the encoder rows (satisfies ``RunWithTruth``).

    Attributes
    ----------
    name : str
    t : ndarray, shape (M + 1,)
        Encoder row times kept, s.
    gt : ndarray, shape (M + 1, 3)
        GT poses at those encoder times, relative to the first (which is ``(0, 0, 0)``).
    ticks_left, ticks_right : ndarray, shape (M,)
        Tick increments of the cycles ending at ``t[1:]``.
    clock : ClockFit
        The clock the GT was aligned with.
    path : str
        The run's file ("" if none).
    """

    name: str
    t: FloatArray
    gt: FloatArray
    ticks_left: FloatArray
    ticks_right: FloatArray
    clock: ClockFit
    path: str = ""


def _check_run(run: object, name: str = "run") -> tuple[FloatArray, ...]:
    """``t``, ``gt`` (heading unwrapped), ``ticks_left``, ``ticks_right`` of a run with
    ground truth (:mod:`odokit.calibration.runs`), ``t`` strictly increasing."""
    missing = [a for a in ("t", "gt", "ticks_left", "ticks_right") if not hasattr(run, a)]
    if missing:
        raise OdokitInputError(
            f"Expected `{name}` to be a run with t, gt, ticks_left and ticks_right, got "
            f"{type(run).__name__} without {', '.join(missing)}"
        )
    gt = as_finite(run.gt, f"{name}.gt")  # type: ignore[attr-defined]
    if gt.ndim != 2 or gt.shape[1] != 3 or gt.shape[0] < 2:
        raise OdokitInputError(
            f"Expected `{name}.gt` to have shape (N + 1, 3) with N >= 1, got {gt.shape}"
        )
    check_gt_position(gt, name)  # beyond 1e8 m the clock's fit overflows
    n = gt.shape[0] - 1
    out = [gt]
    for attr, shape in (("t", (n + 1,)), ("ticks_left", (n,)), ("ticks_right", (n,))):
        arr = as_finite(getattr(run, attr), f"{name}.{attr}")
        if arr.shape != shape:
            raise OdokitInputError(
                f"Expected `{name}.{attr}` to have shape {shape} (gt has {n + 1} rows), "
                f"got {arr.shape}"
            )
        out.append(arr)
    gt, t, tl, tr = out
    if np.any(np.diff(t) <= 0.0):
        k = int(np.flatnonzero(np.diff(t) <= 0.0)[0])
        raise OdokitInputError(
            f"Expected `{name}.t` to increase strictly, got {t[k + 1]!r} after {t[k]!r} "
            f"at row {k + 1}"
        )
    gt = gt.copy()
    gt[:, 2] = np.unwrap(gt[:, 2])
    return t, gt, tl, tr


def _as_count(value: object, name: str, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < least:
        raise OdokitInputError(f"Expected `{name}` to be an integer >= {least}, got {value!r}")
    return int(value)


def _signals(
    gt: FloatArray, dl: FloatArray, dr: FloatArray, base: float, lag: int
) -> tuple[FloatArray, FloatArray]:
    """GT window changes ``g`` (2, N + 1 - lag) and odometry signals ``q`` (2, N + 1) of
    the heading and distance channels (module docstring)."""
    th = gt[:, 2]
    dth = th[lag:] - th[:-lag]
    mid = 0.5 * (th[lag:] + th[:-lag])
    dx, dy = gt[lag:, 0] - gt[:-lag, 0], gt[lag:, 1] - gt[:-lag, 1]
    forward = (np.cos(mid) * dx + np.sin(mid) * dy) / np.sinc(dth / (2.0 * np.pi))
    q = np.stack(
        [
            np.concatenate(([0.0], np.cumsum((dr - dl) / base))),
            np.concatenate(([0.0], np.cumsum(0.5 * (dl + dr)))),
        ]
    )
    return np.stack([dth, forward]), q


def _fit(
    t: FloatArray, g: FloatArray, q: FloatArray, opts: tuple[int, int, float, bool]
) -> tuple[FloatArray, FloatArray, FloatArray, int]:
    """Joint fit of the channels ``g``, ``q``; returns ``x = (offset, rate, k...)``, its
    standard errors (rate 0 when not fitted), the unweighted residuals and the windows."""
    lag, block, max_offset, fit_rate = opts
    ch = Channels(t, g, q, lag)
    s = ch.windows(-max_offset, max_offset, 0.0)
    o0, (k0, sig0) = grid_offset(ch, max_offset, s)
    x, s, sigma = fit_channels(ch, np.concatenate(([o0, 0.0], k0)), fit_rate, sig0)
    res, jac = ch.residual(x, s)
    free = [0, 1, *range(2, x.size)] if fit_rate else [0, *range(2, x.size)]
    se = np.zeros(x.size)
    se[free] = sandwich_se(jac[:, :, free] / sigma[:, None, None], res / sigma[:, None], lag, block)
    return x, se, res, int(s.size)


def estimate_clock(
    run: RunWithTruth,
    robot: object,
    *,
    rate: bool | None = None,
    lag: int = 4,
    block: int = 40,
    max_offset: float = 0.5,
    min_turn: float = 0.1,
    min_distance: float = 0.2,
) -> ClockFit:
    """Offset and rate of a run's GT clock relative to its encoders (module docstring).

    Parameters
    ----------
    run : RunWithTruth
        ``t``, ``gt``, ``ticks_left``, ``ticks_right`` (:mod:`odokit.calibration.runs`).
    robot : DiffDrive
        Geometry converting ticks to the odometry's heading and distance (its wheel-base
        and mean diameter errors are absorbed by the fitted scales).
    rate : bool or None
        Fit the clock-rate error (True), fix it at 0 (False), or fit it only on runs
        lasting at least 30 s (None, the default; module docstring).
    lag : int
        Rows over which headings and positions are differenced (>= 1).
    block : int
        Windows per block of the sandwich standard errors (>= 2 * lag recommended).
    max_offset : float
        Half-width of the coarse offset search, s (> 0).
    min_turn : float
        Least span of the odometry heading for the heading channel, rad.
    min_distance : float
        Least path length of the odometry for the distance channel, m.

    Returns
    -------
    ClockFit
        Offset 0 with an infinite standard error (undetermined) when the run is too short
        for the offset search (fewer than ``3 + 2 lag`` windows within ``max_offset`` of its
        ends) or no channel passes its checks.
    """
    t, gt, tl, tr = _check_run(run)
    t = t - t[0]  # the offset is at the first sample: epoch times (1.6e9 s) moved it 14 ms
    bot = check_robot(robot)
    if rate is not None and not isinstance(rate, bool | np.bool_):
        raise OdokitInputError(f"Expected `rate` to be True, False or None, got {rate!r}")
    lag = _as_count(lag, "lag", 1)
    block = _as_count(block, "block", 1)
    max_offset = as_positive_scalar(max_offset, "max_offset")
    min_turn = as_positive_scalar(min_turn, "min_turn")
    min_distance = as_positive_scalar(min_distance, "min_distance")
    fit_rate = bool(t[-1] - t[0] >= _AUTO_RATE_SPAN) if rate is None else bool(rate)
    dl, dr = bot.wheel_distances(tl, tr)
    g, q = _signals(gt, dl, dr, bot.wheel_base, lag)
    n_win = Channels(t, g, q, lag).windows(-max_offset, max_offset, 0.0).size
    path = float(np.sum(np.abs(np.diff(q[1]))))
    active = [c for c, ok in enumerate((np.ptp(q[0]) >= min_turn, path >= min_distance)) if ok]
    if n_win < 3 + 2 * lag:  # too short for the offset search (a 4 s turn at 5 Hz): unknown
        active = []
    scales = np.full(2, np.nan)
    rms = np.sqrt(np.mean((g - (q[:, lag:] - q[:, :-lag])) ** 2, axis=1))  # offset 0, scale 1
    while active:
        x, se, res, n = _fit(t, g[active], q[active], (lag, block, max_offset, fit_rate))
        k, k_se = x[2:], se[2:]
        scales[active] = k
        ok = (k >= _SCALES[0]) & (k <= _SCALES[1]) & (k_se <= _SCALE_SE * k)
        if np.all(ok):
            rms[active] = np.sqrt(np.mean(res**2, axis=1))
            return ClockFit(
                float(x[0]), float(x[1]), float(se[0]), float(se[1]), float(scales[0]),
                float(rms[0]), n, float(scales[1]), float(rms[1]),
            )  # fmt: skip
        active = [c for c, good in zip(active, ok, strict=True) if good]
    return ClockFit(
        0.0, 0.0, math.inf, math.inf, float(scales[0]), float(rms[0]), int(g.shape[1]),
        float(scales[1]), float(rms[1]),
    )  # fmt: skip


def align_run(run: RunWithTruth, clock: ClockFit) -> AlignedRun:
    """The run with its GT resampled at the encoder rows under ``clock``.

    Each encoder row ``j`` is matched with the GT time ``g_j`` that maps to ``t[j]``
    (module docstring); the GT is interpolated linearly there (heading unwrapped). Rows
    whose ``g_j`` lies outside the GT's time span are dropped, the GT is re-referenced to
    the first kept row (``relative_pose`` from the interpolated start pose, so the first
    pose is ``(0, 0, 0)``), and the ticks trimmed to the kept rows' cycles (those of the
    first kept row belong to the cycle before it and are dropped).

    Parameters
    ----------
    run : RunWithTruth
    clock : ClockFit

    Returns
    -------
    AlignedRun
    """
    t, gt, tl, tr = _check_run(run)
    if not isinstance(clock, ClockFit):
        raise OdokitInputError(f"Expected `clock` to be a ClockFit, got {type(clock).__name__}")
    if not (math.isfinite(clock.offset) and math.isfinite(clock.rate) and clock.rate > -1.0):
        raise OdokitInputError(
            f"Expected `clock` to have a finite offset and a rate > -1, got offset "
            f"{clock.offset!r} and rate {clock.rate!r}"
        )
    t0 = t[0]
    g = t0 + (t - t0 - clock.offset) / (1.0 + clock.rate)
    span = 1e-9 * max(1.0, float(t[-1] - t0))  # rounding of the inverse map
    keep = np.flatnonzero((g >= t0 - span) & (g <= t[-1] + span))
    if keep.size < 2:
        raise OdokitInputError(
            f"Expected `clock` to map at least two encoder rows into the GT span, got "
            f"{keep.size} (offset {clock.offset} s over a run of {t[-1] - t0:.6g} s)"
        )
    lo, hi = int(keep[0]), int(keep[-1])
    gk = np.clip(g[lo : hi + 1], t0, t[-1])
    poses = np.stack([np.interp(gk, t, gt[:, k]) for k in range(3)], axis=1)
    rel = relative_pose(poses[0], poses)
    return AlignedRun(
        str(getattr(run, "name", "")),
        t[lo : hi + 1].copy(),
        rel,
        tl[lo:hi].copy(),
        tr[lo:hi].copy(),
        clock,
        str(getattr(run, "path", "") or ""),
    )


def estimate_clocks(
    runs: Sequence[RunWithTruth], robot: object, name: str = "runs"
) -> list[ClockFit]:
    """:func:`estimate_clock` of each of ``runs``, a refusal naming the run (its place in
    ``name`` and its file); a bad ``robot`` is refused as such, once."""
    check_robot(robot)
    out = []
    for i, r in enumerate(runs):
        try:
            out.append(estimate_clock(r, robot))
        except OdokitInputError as exc:
            raise OdokitInputError(f"`{run_label(f'{name}[{i}]', r)}`: {exc}") from None
    return out

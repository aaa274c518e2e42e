"""Research prototype for issue 12 ("Honest on a real robot").

Contents
--------
1. :func:`estimate_clock_offset` -- the time offset between the ground truth and the
   encoders of one run, by least squares over a sub-sample shift of the heading rate and
   the speed (linear interpolation), with a curvature standard error and half-run estimates.
2. Extra Kelly-style error sources (:class:`TurnSlip`, :func:`along_track_slip`,
   ``GyroNoise`` as a per-time heading term) and a per-run random deviation of the
   systematic parameters (:class:`RandomParameters`), besides the wheel noise of eq. 4.
3. The windowed whole-trajectory likelihood (:func:`build_windows`, :func:`deviance`): the
   relative pose of ground truth over non-overlapping windows compared with odometry's,
   a linear mixed model with fixed effects (systematic parameter corrections, lever arm
   of the tracking marker, per-run clock-offset refinements), per-run random effects and
   per-window covariances linear in the variance parameters; restricted maximum
   likelihood (REML) fit (:func:`fit`) with profile-likelihood intervals
   (:func:`profile_intervals`).
4. :func:`predict_end_covariance` -- the model's covariance of a held-out run's end pose.

Notation. Pose ``p = (x, y, theta)``; error = ground truth minus odometry. ``R(a)`` the 2-D
rotation. Relative parameters ``delta = (dD_L / D_L, dD_R / D_R, dB / B)``.

Derivations (summarised; details at each function)
--------------------------------------------------
Window residual. For a window of samples ``a..b`` (``b = a + W``), odometry's relative
pose in its own start frame is ``q_o = (R(-th_a)(p_b - p_a), th_b - th_a)`` and the ground
truth's the same expression of its (clock-aligned, lever-arm corrected) poses. To first
order ``r = q_gt - q_o = X beta + Z u_run + e`` with

* ``X beta``: ``J_delta delta`` (odometry's sensitivity to the parameters, finite
  differences), ``(R(dth_gt) - I) l`` for the marker lever arm ``l`` (see
  :func:`lever_arm_columns`) and ``(d q_gt / d tau) d tau_run`` for the clock;
* ``Z u_run``: the run's own parameter deviation ``u ~ N(0, S_re)``, ``Z = J_delta``;
* ``e ~ N(0, C_w)``, ``C_w = sum_j v_j U_wj``: every variance parameter ``v_j`` multiplies a
  unit covariance ``U_wj`` (Kelly's eq. 9 is linear in the input densities; the ground-truth
  noise terms are linear in its variances).

Windows are separated by one skipped sample so that no ground-truth sample is shared and
no wheel sample is shared: given the random effects, residuals of different windows are
independent (exactly, for white input noise and white ground-truth noise).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, minimize

from odokit.core.kelly import (
    EncoderNoise,
    ErrorModel,
    GyroNoise,
    InputDensity,
    Trajectory,
    WheelNoise,
    propagate,
)
from odokit.io.optiodom import OptiOdomRun
from odokit.core.kinematics import integrate
from odokit.core.robot import DiffDrive

F = NDArray[np.float64]
CHI2_1_95 = 3.841458820694124
CHI2_3_95 = 7.814727903251178
DT = 0.05


# ------------------------------------------------------------------ 1. clock offsets
@dataclass(frozen=True)
class ClockOffset:
    """Clock offset of one run: ``gt(t) ~ odometry(t - tau)`` (tau > 0: ground truth lags).

    ``se`` is the curvature standard error (inflated for the smoothing of the rates);
    ``first``, ``second`` the estimates from each half of the run (a drift indicator).
    """

    tau: float
    se: float
    first: float
    second: float
    rate: float = 0.0  # clock-rate mismatch: shift(t) = tau + rate (t - t_mid)
    t_mid: float = 0.0


def _rates(t: F, p: F, h: int) -> tuple[F, F, F]:
    """Speed and heading rate by central differences over +-h samples, at ``t[h:-h]``."""
    d = p[2 * h :] - p[: -2 * h]
    span = t[2 * h :] - t[: -2 * h]
    return t[h:-h], np.hypot(d[:, 0], d[:, 1]) / span, d[:, 2] / span


def _shift_sse(tau: float, tm: F, vg: F, wg: F, vo: F, wo: F, idx: F, rate: float = 0.0, tc: float = 0.0) -> float:
    """Normalised SSE of the ground truth's rates against odometry's shifted by ``tau``.

    ``S(tau) = sum_k [(v_g - a v_o(t - tau))^2 / var v_g + (w_g - b w_o(t - tau))^2 / var
    w_g]`` over the samples ``idx`` whose shifted time lies inside the run, with the scales
    ``a``, ``b`` refitted by least squares (they absorb calibration scale errors), divided
    by the number of samples used (so shifts that lose samples are not favoured).
    """
    ts = tm[idx] - tau - rate * (tm[idx] - tc)
    ok = (ts >= tm[0]) & (ts <= tm[-1])
    if ok.sum() < 10:
        return math.inf
    ts = ts[ok]
    total = 0.0
    for g, o in ((vg, vo), (wg, wo)):
        y = g[idx][ok]
        x = np.interp(ts, tm, o)
        var = float(np.var(g[idx])) + 1e-12
        sxx = float(x @ x)
        a = float(x @ y) / sxx if sxx > 0 else 0.0
        total += float(np.sum((y - a * x) ** 2)) / var
    return total / ok.sum()


def _argmin_shift(tm: F, vg: F, wg: F, vo: F, wo: F, idx: F, max_shift: float, step: float) -> tuple[float, float, float]:
    """Grid search then a parabola through the best three points; returns (tau, S, S'')."""
    grid = np.arange(-max_shift, max_shift + 0.5 * step, step)
    s = np.array([_shift_sse(float(g), tm, vg, wg, vo, wo, idx) for g in grid])
    k = int(np.argmin(s))
    if 0 < k < grid.size - 1 and np.all(np.isfinite(s[k - 1 : k + 2])):
        s0, s1, s2 = s[k - 1], s[k], s[k + 1]
        curv = (s0 - 2 * s1 + s2) / step**2
        off = 0.5 * (s0 - s2) / (s0 - 2 * s1 + s2) * step if curv > 0 else 0.0
        return float(grid[k] + off), float(s1), float(curv)
    return float(grid[k]), float(s[k]), 0.0


def estimate_clock_offset(
    run: OptiOdomRun,
    robot: DiffDrive,
    *,
    max_shift: float = 1.0,
    step: float = 0.005,
    half: int = 2,
) -> ClockOffset:
    """Least-squares sub-sample shift between ground truth and encoder rates.

    Parameters
    ----------
    run : a run with ground truth
    robot : parameters converting ticks to wheel distances
    max_shift : largest |tau| searched, s
    step : grid step, s (refined by a parabola)
    half : half-width of the central differences, samples

    Returns
    -------
    ClockOffset

    Notes
    -----
    Speed and heading rate are both used: heading rate alone is flat on straight lines and
    on circles; speed changes at every start and stop. Standard error: for a least-squares
    criterion ``S`` normalised per sample, ``var(tau) ~ 2 s2 / (n S'')`` with ``s2 = S_min /
    2`` (two normalised series) and ``n`` the samples used, inflated by ``sqrt(2 half + 1)``
    because central differences over ``2 half + 1`` samples correlate neighbours.
    """
    dl, dr = run.wheel_distances(robot)
    odo = integrate(dl, dr, robot.wheel_base)
    tm, vg, wg = _rates(run.t, run.gt, half)
    _, vo, wo = _rates(run.t, odo, half)
    n = tm.size
    idx_all = np.arange(n)
    tau, smin, curv = _argmin_shift(tm, vg, wg, vo, wo, idx_all, max_shift, step)
    first = _argmin_shift(tm, vg, wg, vo, wo, idx_all[: n // 2], max_shift, step)[0]
    second = _argmin_shift(tm, vg, wg, vo, wo, idx_all[n // 2 :], max_shift, step)[0]
    se = math.inf
    if curv > 0:
        se = math.sqrt(2 * (smin / 2) / (n * curv) * (2 * half + 1))
    # joint offset and rate: start from the half-run estimates, refine (Nelder-Mead)
    tc = 0.5 * (tm[0] + tm[-1])
    sep = 0.5 * (tm[-1] - tm[0])
    rate0 = (second - first) / sep if sep > 0 else 0.0
    res = minimize(
        lambda z: _shift_sse(z[0], tm, vg, wg, vo, wo, idx_all, z[1] * 1e-3, tc),
        np.array([tau, 1e3 * rate0]),
        method="Nelder-Mead",
        options={"xatol": 1e-5, "fatol": 1e-9},
    )
    if res.fun <= _shift_sse(tau, tm, vg, wg, vo, wo, idx_all, 0.0, tc):
        return ClockOffset(float(res.x[0]), se, first, second, float(res.x[1]) * 1e-3, tc)
    return ClockOffset(tau, se, first, second, 0.0, tc)


def aligned_ground_truth(run: OptiOdomRun, tau: float, rate: float = 0.0, tc: float = 0.0) -> F:
    """Ground truth at the encoders' instants: ``gt(t + tau + rate (t - tc))`` (linear
    interpolation, held constant beyond the ends -- the robot is at rest there)."""
    ts = run.t + tau + rate * (run.t - tc)
    return np.stack([np.interp(ts, run.t, run.gt[:, j]) for j in range(3)], axis=1)


# ------------------------------------------------------------------ 2. error sources
@dataclass(frozen=True)
class TurnSlip:
    """Heading noise per radian turned: variance ``sigma**2 |dtheta|`` per sample.

    Derivation: slip of the wheels' contact patches while turning (largest on the spot,
    where the tyres scrub) adds a white heading input error whose variance grows with the
    angle turned, not with the distance driven. As a Kelly source it is an input density
    ``q_tt = sigma^2 |dtheta|`` (``q_ss = q_st = 0``), so eq. 9 propagates it like any other
    heading noise (its position effect comes through ``Phi``). On a spot turn eq. 4 gives
    ``(k_L^2 + k_R^2) |dtheta| / (2 B)``: the same shape; the two separate on arcs and lines.
    Implemented through odokit's public :class:`InputDensity` (per-time density ``q / dt``).
    """

    sigma: float

    def _density(self, traj: Trajectory) -> InputDensity:
        dt = traj.durations("TurnSlip")
        q = np.zeros((traj.n, 2, 2))
        with np.errstate(divide="ignore", invalid="ignore"):
            q[:, 1, 1] = np.where(dt > 0, self.sigma**2 * np.abs(traj.dtheta) / dt, 0.0)
        return InputDensity(q, per="time")

    def increments(self, traj: Trajectory) -> F:
        return self._density(traj).increments(traj)

    def current(self, traj: Trajectory) -> F | None:
        return None

    def scaled(self, f: float) -> TurnSlip:
        return TurnSlip(self.sigma * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"turn_sigma": self.sigma}


@dataclass(frozen=True)
class TurnDisplacement:
    """Distance noise per radian turned: variance ``sigma**2 |dtheta|`` of the distance input.

    Derivation: a spot turn scrubs the tyres and can displace the axle centre. Kelly's input
    model has a distance and a heading input only, so the displacement is modelled along
    the current heading (``q_ss = sigma^2 |dtheta|``); over a turn the heading sweeps, so
    the position covariance it produces spreads over both axes. Zero on straight lines.
    """

    sigma: float

    def _density(self, traj: Trajectory) -> InputDensity:
        dt = traj.durations("TurnDisplacement")
        q = np.zeros((traj.n, 2, 2))
        with np.errstate(divide="ignore", invalid="ignore"):
            q[:, 0, 0] = np.where(dt > 0, self.sigma**2 * np.abs(traj.dtheta) / dt, 0.0)
        return InputDensity(q, per="time")

    def increments(self, traj: Trajectory) -> F:
        return self._density(traj).increments(traj)

    def current(self, traj: Trajectory) -> F | None:
        return None

    def scaled(self, f: float) -> TurnDisplacement:
        return TurnDisplacement(self.sigma * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"turn_disp_sigma": self.sigma}


def along_track_slip(sigma: float) -> EncoderNoise:
    """Common-mode distance noise, variance ``sigma**2 |ds|`` (both wheels slip together).

    Eq. 4 with ``k_L = k_R = k`` gives distance variance ``k^2 |ds| / 2`` *tied* to heading
    variance ``2 k^2 |ds| / B^2``; this term adds distance variance alone (Kelly's
    encoder random walk ``sigma_vv = alpha |V|`` with ``alpha = sigma^2``).
    """
    return EncoderNoise(sigma**2)


def heading_per_time(sigma: float) -> GyroNoise:
    """Heading noise per second, variance ``sigma**2 dt`` (a speed-dependent term: per
    metre driven its variance is ``sigma^2 / v``, larger when the robot is slow)."""
    return GyroNoise(sigma**2)


@dataclass(frozen=True)
class RandomParameters:
    """A run's own deviation of the relative parameters ``u ~ N(0, diag(sd_d^2, sd_d^2,
    sd_b^2))`` (diameters, wheel base), constant over the run.

    Pose error ``J(t) u`` with ``J`` the sensitivity of odometry to the parameters, so the
    covariance ``J S J^T`` is fully correlated along the run and grows with distance (like
    the uncertainty of calibrated parameters, which enters the same way with ``S`` replaced
    by the estimate's covariance).
    """

    sd_diameter: float
    sd_base: float

    def matrix(self) -> F:
        return np.diag([self.sd_diameter**2, self.sd_diameter**2, self.sd_base**2])


# Variance parameters of the windowed model (each is a standard deviation; variance = s^2).
TERMS: dict[str, tuple[str, ...]] = {
    "W": ("k_left", "k_right"),  # eq. 4
    "S": ("k_sym",),  # eq. 4 with k_left = k_right
    "C": ("cd_pos", "cd_head"),  # constant diagonal growth per second (the ROS-style model)
    "T": ("turn",),  # heading per radian turned
    "D": ("turn_disp",),  # distance per radian turned
    "E": ("along",),  # common-mode distance per metre
    "G": ("per_time",),  # heading per second
    "R": ("re_diameter", "re_base"),  # per-run random parameters
    "N": ("gt_pos", "gt_head"),  # ground-truth noise (nuisance)
}
UNIT_SOURCES = {
    "k_sym": lambda: WheelNoise(1.0, 1.0),
    "k_left": lambda: WheelNoise(1.0, 0.0),
    "k_right": lambda: WheelNoise(0.0, 1.0),
    "turn": lambda: TurnSlip(1.0),
    "turn_disp": lambda: TurnDisplacement(1.0),
    "along": lambda: along_track_slip(1.0),
    "per_time": lambda: heading_per_time(1.0),
}


def error_model(sd: dict[str, float]) -> ErrorModel:
    """The Kelly error model of the input-noise terms in ``sd`` (unknown names ignored)."""
    m = ErrorModel()
    if sd.get("k_sym", 0):
        m = m + WheelNoise(abs(sd["k_sym"]), abs(sd["k_sym"]))
    if sd.get("k_left", 0) or sd.get("k_right", 0):
        m = m + WheelNoise(abs(sd.get("k_left", 0.0)), abs(sd.get("k_right", 0.0)))
    if sd.get("turn", 0):
        m = m + TurnSlip(abs(sd["turn"]))
    if sd.get("turn_disp", 0):
        m = m + TurnDisplacement(abs(sd["turn_disp"]))
    if sd.get("along", 0):
        m = m + along_track_slip(abs(sd["along"]))
    if sd.get("per_time", 0):
        m = m + heading_per_time(abs(sd["per_time"]))
    return m


# ------------------------------------------------------------------ 3. windows
def relative_pose(p: F, a: F, b: F) -> F:
    """``(R(-th_a)(p_b - p_a), th_b - th_a)`` for index arrays ``a``, ``b``, shape (n, 3)."""
    d = p[b, :2] - p[a, :2]
    c, s = np.cos(p[a, 2]), np.sin(p[a, 2])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], p[b, 2] - p[a, 2]], 1)


def lever_arm_correct(gt: F, lever: F) -> F:
    """Axle-centre pose from the marker's: ``p_axle = p_m - (R(th) - I) l``.

    The tracked rigid body's origin sits at ``l`` (robot frame) from the axle centre, so
    ``p_m = p_axle + R(th) l``; the ground truth is given relative to the start pose,
    ``p_m,rel = p_axle,rel + (R(th_rel) - I) l`` (the heading is unaffected).
    """
    out = gt.copy()
    c, s = np.cos(gt[:, 2]), np.sin(gt[:, 2])
    out[:, 0] -= (c - 1) * lever[0] - s * lever[1]
    out[:, 1] -= s * lever[0] + (c - 1) * lever[1]
    return out


def lever_arm_columns(gt: F, a: F, b: F) -> F:
    """``d r / d l`` for the window residuals, shape (n, 3, 2).

    The corrected relative position is ``R(-th_a)[(p_b - p_a) - (R_b - R_a) l]``, and
    ``R(-th_a)(R_b - R_a) = R(dth) - I``: the residual moves by ``-(R(dth) - I) l``. Written
    as ``r0 = X beta + ...`` with ``r0`` the uncorrected residual, the column is
    ``+(R(dth) - I)``.
    """
    dth = gt[b, 2] - gt[a, 2]
    out = np.zeros((a.size, 3, 2))
    out[:, 0, 0] = np.cos(dth) - 1
    out[:, 0, 1] = -np.sin(dth)
    out[:, 1, 0] = np.sin(dth)
    out[:, 1, 1] = np.cos(dth) - 1
    return out


def window_bounds(n: int, w: int, rate: F | None = None) -> tuple[F, F]:
    """Start and end sample indices of non-overlapping windows of about ``w`` samples, one
    sample skipped between windows (no shared ground-truth sample).

    With ``rate`` (|heading rate| per sample, length n + 1) every boundary is moved, within
    +-w/4, to the sample turning least: a residual whose ends fall inside a 1 rad/s spot
    turn changes by 1 mrad per ms of clock error, so boundaries in turns would turn clock
    errors into spurious heading noise (found with the synthetic check).
    """
    if rate is None:
        a = np.arange(0, n - w + 1, w + 1)
        return a, a + w
    q = max(1, w // 4)
    cuts = [0]
    while cuts[-1] + w + 1 + q <= n:
        lo, hi = cuts[-1] + w - q, min(cuts[-1] + w + q, n - 1)
        k = lo + int(np.argmin(rate[lo : hi + 1]))
        cuts.append(k)
        cuts.append(k + 1)  # next window starts one sample later
    a = np.array(cuts[0::2][: len(cuts) // 2])
    b = np.array(cuts[1::2][: a.size])
    return a, b


def perturbed(robot: DiffDrive, delta: F) -> DiffDrive:
    return robot.with_parameters(
        left_diameter=robot.left_diameter * (1 + delta[0]),
        right_diameter=robot.right_diameter * (1 + delta[1]),
        wheel_base=robot.wheel_base * (1 + delta[2]),
    )


def odometry(run: OptiOdomRun, robot: DiffDrive) -> F:
    dl, dr = run.wheel_distances(robot)
    return integrate(dl, dr, robot.wheel_base)


def parameter_jacobian(run: OptiOdomRun, robot: DiffDrive, a: F, b: F, h: float = 1e-6) -> F:
    """``d q_o / d delta`` for windows ``(a, b)`` by central differences, shape (n, 3, 3).

    The residual is ``q_gt - q_o``; a true parameter ``(1 + delta)`` times the assumed one
    makes the truth differ from odometry by ``+J delta`` to first order, so ``Z = J``.
    """
    out = np.empty((a.size, 3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        qp = relative_pose(odometry(run, perturbed(robot, e)), a, b)
        qm = relative_pose(odometry(run, perturbed(robot, -e)), a, b)
        out[:, :, j] = (qp - qm) / (2 * h)
    return out


def gt_noise_units(qgt: F) -> tuple[F, F]:
    """Unit covariances of the window residual from ground-truth noise at both ends.

    White noise ``N(0, s_p^2 I)`` on each position and ``N(0, s_h^2)`` on each heading.
    ``d q / d p_b = R(-th_a)``, ``d q / d p_a = -R(-th_a)``: isotropic noise stays
    ``s_p^2 I`` in any frame, so the position part is ``2 s_p^2 diag(1, 1, 0)``.
    ``d q / d th_a = (dy, -dx, -1)`` (``dx, dy`` the relative position) and ``d q / d th_b
    = (0, 0, 1)``: heading part ``s_h^2 (g g^T + e3 e3^T)``.
    """
    n = qgt.shape[0]
    up = np.zeros((n, 3, 3))
    up[:, 0, 0] = up[:, 1, 1] = 2.0
    g = np.stack([qgt[:, 1], -qgt[:, 0], -np.ones(n)], 1)
    uh = np.einsum("ni,nj->nij", g, g)
    uh[:, 2, 2] += 1.0
    return up, uh


@dataclass
class Windows:
    """Windowed residuals of a set of runs at a linearization point.

    Attributes
    ----------
    run : (n,) run index of each window (sorted)
    r : (n, 3) residuals ``q_gt - q_o`` (clock aligned at ``taus``, no lever-arm correction)
    x : (n, 3, p) fixed-effect design: delta (3), lever arm (2), one clock column per run
    z : (n, 3, 3) random-effect design (``J_delta``)
    units : name -> (n, 3, 3) unit covariance of each variance parameter
    duration : (n,) window durations, s
    robot, taus : the linearization point (taus: clocks, (n_runs, 3))
    """

    run: NDArray[np.int64]
    r: F
    x: F
    z: F
    units: dict[str, F]
    duration: F
    robot: DiffDrive
    taus: F
    starts: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def n_runs(self) -> int:
        return int(self.taus.shape[0])


def build_windows(
    runs: Sequence[OptiOdomRun],
    robot: DiffDrive,
    clocks: F,
    window: int = 100,
    names: Sequence[str] = ("k_sym", "k_left", "k_right", "turn", "turn_disp", "along", "per_time"),
) -> Windows:
    """Windowed residuals, designs and unit covariances (see :class:`Windows`).

    ``clocks`` is (n_runs, 3): offset ``tau`` (s), rate (dimensionless) and reference time
    ``tc`` of each run. Clock columns: ``d r / d tau`` and ``d r / d rate`` by central
    differences of the interpolated ground truth (h = 0.01 s; rate per 1e-3); a run's
    refinements then enter linearly as fixed effects (two per run).
    """
    clocks = np.asarray(clocks, dtype=float)
    nr = len(runs)
    p = 5 + 2 * nr
    rr, xx, zz, runi, dur = [], [], [], [], []
    units: dict[str, list[F]] = {k: [] for k in (*names, "gt_pos", "gt_head")}
    srcs = {k: UNIT_SOURCES[k]() for k in names}
    for i, run in enumerate(runs):
        tau, rate, tc = clocks[i]
        n = run.ticks_left.shape[0]
        dl0, dr0 = run.wheel_distances(robot)
        w_abs = np.abs(np.convolve(np.r_[0.0, (dr0 - dl0) / robot.wheel_base], np.ones(5) / 5, "same"))
        a, b = window_bounds(n, window, w_abs)
        gt = aligned_ground_truth(run, tau, rate, tc)
        qgt = relative_pose(gt, a, b)
        qo = relative_pose(odometry(run, robot), a, b)
        x = np.zeros((a.size, 3, p))
        x[:, :, :3] = parameter_jacobian(run, robot, a, b)
        x[:, :, 3:5] = lever_arm_columns(gt, a, b)
        for col, (dtau, drate) in ((5 + 2 * i, (0.01, 0.0)), (6 + 2 * i, (0.0, 1e-5))):
            hp = relative_pose(aligned_ground_truth(run, tau + dtau, rate + drate, tc), a, b)
            hm = relative_pose(aligned_ground_truth(run, tau - dtau, rate - drate, tc), a, b)
            x[:, :, col] = (hp - hm) / (2 * (dtau + drate / 1e-3))
        rr.append(qgt - qo)
        xx.append(x)
        zz.append(x[:, :, :3].copy())
        runi.append(np.full(a.size, i))
        dur.append(run.t[b] - run.t[a])
        dl, dr = run.wheel_distances(robot)
        for k in names:
            cov = np.empty((a.size, 3, 3))
            for j in range(a.size):
                traj = Trajectory.from_wheels(
                    dl[a[j] : b[j]],
                    dr[a[j] : b[j]],
                    robot.wheel_base,
                    dt=np.diff(run.t[a[j] : b[j] + 1]),
                )
                cov[j] = propagate(traj, srcs[k], engine="numpy").cov
            units[k].append(cov)
        up, uh = gt_noise_units(qgt)
        units["gt_pos"].append(up)
        units["gt_head"].append(uh)
        # constant diagonal growth: diag(q_p, q_p, q_h) per second of the window
        tw = (run.t[b] - run.t[a])[:, None, None]
        units.setdefault("cd_pos", []).append(tw * np.diag([1.0, 1.0, 0.0]))
        units.setdefault("cd_head", []).append(tw * np.diag([0.0, 0.0, 1.0]))
    return Windows(
        np.concatenate(runi),
        np.concatenate(rr),
        np.concatenate(xx),
        np.concatenate(zz),
        {k: np.concatenate(v) for k, v in units.items()},
        np.concatenate(dur),
        robot,
        clocks,
    )


# ------------------------------------------------------------------ likelihood
@dataclass(frozen=True)
class REMLParts:
    deviance: float
    beta: F
    beta_cov: F


def _reml(win: Windows, cov: F, s_re: F) -> REMLParts:
    """-2 log restricted likelihood of the linear mixed model, vectorised over windows.

    Per run ``k``: ``r_k ~ N(X_k beta, V_k)``, ``V_k = D_k + Z_k S Z_k^T`` (``D_k`` block
    diagonal of the window covariances). Woodbury with a possibly singular ``S``:
    ``V^-1 = D^-1 - D^-1 Z H Z^T D^-1``, ``H = (I + S M)^-1 S``, ``M = Z^T D^-1 Z``, and
    ``log|V| = log|D| + log|I + S M|``. With ``A = sum_k X_k^T V_k^-1 X_k`` and
    ``c = sum_k X_k^T V_k^-1 r_k``: ``beta_hat = A^-1 c`` and
    ``-2 l_R = sum_k (log|V_k| + r_k^T V_k^-1 r_k) - c^T A^-1 c + log|A|`` (+ const).
    """
    try:
        lc = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return REMLParts(math.inf, np.zeros(win.x.shape[2]), np.eye(win.x.shape[2]))
    dinv = np.linalg.inv(cov)
    logdet = 2.0 * np.log(np.diagonal(lc, axis1=1, axis2=2)).sum()
    dr = np.einsum("nij,nj->ni", dinv, win.r)
    rdr = np.einsum("ni,ni->", win.r, dr)
    xdr = np.einsum("nik,ni->k", win.x, dr)
    dx = np.einsum("nij,njk->nik", dinv, win.x)
    xdx = np.einsum("nil,nik->lk", win.x, dx)
    if np.any(s_re):
        starts = np.flatnonzero(np.r_[True, np.diff(win.run) != 0])
        zdr = np.add.reduceat(np.einsum("nik,ni->nk", win.z, dr), starts, axis=0)
        zdz = np.add.reduceat(np.einsum("nil,nik->nlk", win.z, np.einsum("nij,njk->nik", dinv, win.z)), starts, axis=0)
        zdx = np.add.reduceat(np.einsum("nil,nik->nlk", win.z, dx), starts, axis=0)
        eye = np.eye(3)
        k = eye + s_re[None] @ zdz
        h = np.linalg.solve(k, np.broadcast_to(s_re, k.shape))
        logdet += float(np.sum(np.linalg.slogdet(k)[1]))
        rdr -= float(np.einsum("ki,kij,kj->", zdr, h, zdr))
        xdr = xdr - np.einsum("kil,kij,kj->l", zdx, h, zdr)
        xdx = xdx - np.einsum("kil,kij,kjm->lm", zdx, h, zdx)
    try:
        la = np.linalg.cholesky(xdx)
    except np.linalg.LinAlgError:
        return REMLParts(math.inf, np.zeros(win.x.shape[2]), np.eye(win.x.shape[2]))
    beta = np.linalg.solve(xdx, xdr)
    dev = float(logdet + rdr - xdr @ beta + 2.0 * np.log(np.diag(la)).sum())
    return REMLParts(dev, beta, np.linalg.inv(xdx))


@dataclass(frozen=True)
class Spec:
    """Which variance parameters are free; the others are held at ``fixed`` (default 0)."""

    free: tuple[str, ...]
    fixed: tuple[tuple[str, float], ...] = ()

    @staticmethod
    def from_terms(terms: str) -> Spec:
        return Spec(tuple(n for t in terms for n in TERMS[t]))


def _assemble(win: Windows, sd: dict[str, float]) -> tuple[F, F]:
    cov = np.zeros_like(win.r[:, :, None] * win.r[:, None, :])
    for name, u in win.units.items():
        s = sd.get(name, 0.0)
        if s:
            cov += s * s * u
    cov += 1e-16 * np.eye(3)
    s_re = RandomParameters(sd.get("re_diameter", 0.0), sd.get("re_base", 0.0)).matrix()
    return cov, s_re


def deviance(win: Windows, sd: dict[str, float]) -> REMLParts:
    """REML deviance at the standard deviations ``sd`` (names of :data:`TERMS`)."""
    cov, s_re = _assemble(win, sd)
    return _reml(win, cov, s_re)


# typical scales, used to condition the optimiser (sd = scale * z)
SCALE = {
    "k_sym": 1e-3,
    "cd_pos": 3e-4,
    "cd_head": 1e-3,
    "k_left": 1e-3,
    "k_right": 1e-3,
    "turn": 3e-3,
    "turn_disp": 1e-3,
    "along": 1e-3,
    "per_time": 1e-3,
    "re_diameter": 1e-3,
    "re_base": 1e-3,
    "gt_pos": 1e-3,
    "gt_head": 2e-3,
}


@dataclass(frozen=True)
class Fit:
    spec: Spec
    sd: dict[str, float]
    deviance: float
    beta: F
    beta_cov: F
    n_params: int
    n_obs: int

    @property
    def aic(self) -> float:
        return self.deviance + 2 * self.n_params

    @property
    def bic(self) -> float:
        return self.deviance + self.n_params * math.log(self.n_obs)


def _objective(win: Windows, spec: Spec) -> tuple[dict[str, float], callable]:  # type: ignore[valid-type]
    base = dict(spec.fixed)

    def f(z: F) -> float:
        sd = dict(base)
        for name, zi in zip(spec.free, z, strict=True):
            sd[name] = SCALE[name] * float(zi)
        return deviance(win, sd).deviance

    return base, f


def fit(win: Windows, spec: Spec, start: dict[str, float] | None = None) -> Fit:
    """REML estimates of the free standard deviations (signs are irrelevant: variances are
    their squares, which lets the optimiser reach a variance of exactly zero)."""
    base, f = _objective(win, spec)
    z0 = np.array([(start or {}).get(n, SCALE[n]) / SCALE[n] for n in spec.free], dtype=float)
    z0 = np.where(np.abs(z0) < 1e-3, 0.3, z0)
    best = None
    for z in (z0, np.ones_like(z0)):
        res = minimize(f, z, method="Nelder-Mead", options={"xatol": 1e-5, "fatol": 1e-7, "maxiter": 8000, "maxfev": 8000})
        res = minimize(f, res.x, method="Nelder-Mead", options={"xatol": 1e-6, "fatol": 1e-8, "maxiter": 8000, "maxfev": 8000})
        if best is None or res.fun < best.fun:
            best = res
    assert best is not None
    sd = dict(base)
    for name, zi in zip(spec.free, best.x, strict=True):
        sd[name] = abs(SCALE[name] * float(zi))
    parts = deviance(win, sd)
    return Fit(spec, sd, parts.deviance, parts.beta, parts.beta_cov, len(spec.free), win.r.size - win.x.shape[2])


def profile_intervals(win: Windows, best: Fit, names: Sequence[str] | None = None) -> dict[str, tuple[float, float]]:
    """95 % profile-likelihood intervals of the standard deviations.

    For parameter ``j`` the profile deviance ``d_j(s) = min over the others of dev`` is
    compared with ``dev_min + chi2_1(0.95)``; the interval is where it lies below. The
    lower end is 0 when the profile at ``s = 0`` is below the threshold (a boundary; the
    interval is then conservative, the boundary LR being a 50:50 chi2_0/chi2_1 mixture).
    """
    names = list(best.spec.free if names is None else names)
    out: dict[str, tuple[float, float]] = {}
    target = best.deviance + CHI2_1_95
    for name in names:
        others = tuple(n for n in best.spec.free if n != name)

        def prof(s: float, others: tuple[str, ...] = others, name: str = name) -> float:
            sp = Spec(others, (*best.spec.fixed, (name, s)))
            base, f = _objective(win, sp)
            z0 = np.array([best.sd[n] / SCALE[n] for n in others])
            z0 = np.where(np.abs(z0) < 1e-3, 0.1, z0)
            res = minimize(f, z0, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-5, "maxfev": 3000})
            return float(res.fun) - target

        s_hat = best.sd[name]
        scale = max(s_hat, 0.05 * SCALE[name])
        lo = 0.0
        if prof(0.0) > 0:
            lo = brentq(prof, 0.0, s_hat, xtol=1e-3 * scale) if s_hat > 0 else 0.0
        hi_b = s_hat + scale
        for _ in range(30):
            if prof(hi_b) > 0:
                break
            hi_b = s_hat + 2 * (hi_b - s_hat)
        hi = brentq(prof, s_hat, hi_b, xtol=1e-3 * scale)
        out[name] = (lo, hi)
    return out


def relinearize(
    runs: Sequence[OptiOdomRun],
    win: Windows,
    beta: F,
    window: int,
    names: Sequence[str] = ("k_sym", "k_left", "k_right", "turn", "turn_disp", "along", "per_time"),
) -> Windows:
    """Windows rebuilt at the updated parameters and clock offsets (lever arm stays a fixed
    effect, its residual is linear)."""
    robot = perturbed(win.robot, beta[:3])
    clocks = win.taus.copy()
    # r(tau + d) = r0 + X d: the residual vanishes at d = -beta (the parameter and lever
    # columns are written with the opposite sign convention, +beta)
    clocks[:, 0] -= beta[5::2]
    clocks[:, 1] -= 1e-3 * beta[6::2]
    return build_windows(runs, robot, clocks, window, names)


# ------------------------------------------------------------------ 4. prediction
def end_parameter_jacobian(run: OptiOdomRun, robot: DiffDrive, h: float = 1e-6) -> F:
    """``d p_end / d delta`` (world frame), central differences, shape (3, 3)."""
    out = np.empty((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        out[:, j] = (odometry(run, perturbed(robot, e))[-1] - odometry(run, perturbed(robot, -e))[-1]) / (2 * h)
    return out


def predict_end_covariance(run: OptiOdomRun, robot: DiffDrive, sd: dict[str, float], beta_cov5: F) -> F:
    """Covariance of the end-pose error of a run with the fitted model (no ground truth).

    ``P = P_input (Kelly eq. 9 of the input terms) + J (S_re + Cov delta_hat) J^T`` plus the
    lever-arm estimate's uncertainty ``L Cov(l_hat) L^T`` with ``L = -(R(th) - I)`` and the
    delta/lever cross-covariance; ``beta_cov5`` is the 5 x 5 block of ``Cov(beta_hat)``.
    """
    dl, dr = run.wheel_distances(robot)
    traj = Trajectory.from_wheels(dl, dr, robot.wheel_base, dt=np.diff(run.t))
    m = error_model(sd)
    p = propagate(traj, m, engine="numpy").cov if m.sources else np.zeros((3, 3))
    th = odometry(run, robot)[-1, 2]
    c, s = math.cos(th), math.sin(th)
    g = np.zeros((3, 5))
    g[:, :3] = end_parameter_jacobian(run, robot)
    g[:2, 3:] = -np.array([[c - 1, -s], [s, c - 1]])
    s_re = RandomParameters(sd.get("re_diameter", 0.0), sd.get("re_base", 0.0)).matrix()
    return p + g[:, :3] @ s_re @ g[:, :3].T + g @ beta_cov5 @ g.T


def end_error(run: OptiOdomRun, robot: DiffDrive, lever: F) -> F:
    """Ground truth (lever-arm corrected) minus odometry at the end, heading wrapped."""
    gt = lever_arm_correct(run.gt[-1:], lever)[0]
    e = gt - odometry(run, robot)[-1]
    e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
    return e


def nees(e: F, p: F, s_gt: F) -> float:
    return float(e @ np.linalg.solve(p + s_gt, e))

"""Clock alignment of ground truth with encoders: synthetic runs with a known clock."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from odokit.calibration.clock import AlignedRun, ClockFit, align_run, estimate_clock
from odokit.calibration.runs import check_runs
from odokit.core.kinematics import integrate
from odokit.core.relative import relative_pose
from odokit.core.robot import DiffDrive
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

ROBOT = DiffDrive(0.2, 0.084, 0.084, 2796.8)
DT = 0.05


@dataclass(frozen=True)
class Run:
    t: np.ndarray
    gt: np.ndarray
    ticks_left: np.ndarray
    ticks_right: np.ndarray
    name: str = "synthetic"


@dataclass(frozen=True)
class _Nameless:
    t: np.ndarray
    gt: np.ndarray
    ticks_left: np.ndarray
    ticks_right: np.ndarray


def ramp_cycles(duration: float) -> tuple[np.ndarray, ...]:
    """A straight line's cycles (as :func:`cycles`): 0.05 m/s until -0.3 s, accelerating
    at 0.2 m/s^2 (0.11 m/s at the run's start) to 0.2 m/s, cruising, decelerating at
    0.2 m/s^2 to rest 2 s before the run's end."""
    tc = np.round(np.arange(-1.0, duration + 1.0 + 1e-9, DT), 12)
    mid = 0.5 * (tc[1:] + tc[:-1])
    v = np.clip(0.11 + 0.2 * mid, 0.05, 0.2)
    v = np.minimum(v, np.clip(0.2 * (duration - 2.0 - mid), 0.0, None))
    return tc, v * DT, v * DT


def cycles(seed: int, duration: float, turns: bool) -> tuple[np.ndarray, ...]:
    """Cycle boundaries from -1 s to ``duration + 1`` s and each cycle's wheel distances:
    0.15 m/s with turns of random sense, 0.6-1.2 rad/s for 0.8-2 s, at rest for the last
    2 s of the run."""
    rng = np.random.default_rng(seed)
    tc = np.round(np.arange(-1.0, duration + 1.0 + 1e-9, DT), 12)
    mid = 0.5 * (tc[1:] + tc[:-1])
    v = np.full(mid.size, 0.15)
    w = np.zeros(mid.size)
    k = 2.0
    while turns and k < duration - 4.0:
        d = rng.uniform(0.8, 2.0)
        w[(mid > k) & (mid < k + d)] = rng.choice([-1.0, 1.0]) * rng.uniform(0.6, 1.2)
        k += d + rng.uniform(1.5, 4.0)
    v[mid > duration - 2.0] = 0.0
    w[mid > duration - 2.0] = 0.0
    half = w * ROBOT.wheel_base / 2
    return tc, (v - half) * DT, (v + half) * DT


def truth_at(tc: np.ndarray, dl: np.ndarray, dr: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """The true pose at times ``tau``: each cycle an arc at constant wheel rates."""
    b = ROBOT.wheel_base
    p = Trajectory.from_wheels(dl, dr, b).poses
    j = np.clip(np.searchsorted(tc, tau, side="right") - 1, 0, dl.size - 1)
    f = (tau - tc[j]) / DT
    ds, dth = 0.5 * f * (dl[j] + dr[j]), f * (dr[j] - dl[j]) / b
    chord, phi = ds * np.sinc(dth / (2 * np.pi)), p[j, 2] + 0.5 * dth
    return np.stack(
        [p[j, 0] + chord * np.cos(phi), p[j, 1] + chord * np.sin(phi), p[j, 2] + dth], axis=1
    )


def synthetic_run(
    seed: int,
    offset: float,
    rate: float,
    *,
    duration: float = 40.0,
    turns: bool = True,
    ramp: bool = False,
    noise: tuple[float, float, float] = (1e-3, 1e-3, 2e-3),
    quantise: bool = True,
) -> tuple[Run, np.ndarray]:
    """A run whose GT row at time ``t_i`` is the true pose at encoder time
    ``t_i + offset + rate * t_i`` (relative to the first, plus white noise); and the true
    poses at the encoder rows, in the same frame. ``ramp``: the straight line of
    :func:`ramp_cycles` instead."""
    tc, dl, dr = ramp_cycles(duration) if ramp else cycles(seed, duration, turns)
    rng = np.random.default_rng(seed + 10_000)
    i0, n = round(1.0 / DT), round(duration / DT)
    t = tc[i0 : i0 + n + 1]
    truth = truth_at(tc, dl, dr, t + offset + rate * (t - t[0]))
    gt = relative_pose(truth[0], truth) + rng.normal(size=truth.shape) * np.asarray(noise)
    at_rows = relative_pose(truth[0], truth_at(tc, dl, dr, t))
    tl = dl[i0 : i0 + n] / ROBOT.left_distance_per_tick
    tr = dr[i0 : i0 + n] / ROBOT.right_distance_per_tick
    if quantise:  # integer ticks of a dithered counter
        tl = np.diff(np.floor(np.concatenate(([0.0], np.cumsum(tl))) + rng.uniform()))
        tr = np.diff(np.floor(np.concatenate(([0.0], np.cumsum(tr))) + rng.uniform()))
    return Run(t, gt, tl, tr), at_rows


@pytest.mark.parametrize("offset", [-0.014, 0.2])
def test_offset_and_rate_are_recovered_within_their_standard_errors(offset: float) -> None:
    run, _ = synthetic_run(3, offset, 1e-3)
    fit = estimate_clock(run, ROBOT)
    assert fit.determined
    assert abs(fit.offset - offset) < 3 * fit.offset_se
    assert abs(fit.rate - 1e-3) < 3 * fit.rate_se
    assert fit.offset_se < 5e-3
    assert fit.rate_se < 2e-4
    assert abs(fit.heading_scale - 1.0) < 0.01
    assert 2e-3 < fit.rms < 4e-3  # differenced 2 mrad noise: 2.8 mrad
    assert fit.n > 700


def test_the_heading_scale_absorbs_a_wheel_base_error() -> None:
    run, _ = synthetic_run(4, 0.05, 0.0)
    fit = estimate_clock(run, ROBOT.with_parameters(wheel_base=0.202), rate=False)
    assert fit.heading_scale == pytest.approx(1.01, abs=0.003)
    assert abs(fit.offset - 0.05) < 3 * fit.offset_se
    assert fit.rate == 0.0 and fit.rate_se == 0.0


@pytest.mark.slow
def test_standard_errors_are_honest_across_seeds() -> None:
    truth = np.array([-0.03, 1e-3])
    est, se = [], []
    for seed in range(30):
        fit = estimate_clock(synthetic_run(100 + seed, *truth)[0], ROBOT)
        est.append([fit.offset, fit.rate])
        se.append([fit.offset_se, fit.rate_se])
    z = (np.array(est) - truth) / np.array(se)
    assert 0.7 <= z[:, 0].std() <= 1.4, z[:, 0]
    assert 0.7 <= z[:, 1].std() <= 1.4, z[:, 1]
    assert abs(z[:, 0].mean()) < 0.6


def test_the_heading_alone_does_not_determine_a_straight_line() -> None:
    # adapted: a straight line is now determined by its distance channel (its stop),
    # so the distance channel is switched off here with a huge min_distance
    run, _ = synthetic_run(5, 0.1, 0.0, turns=False)
    fit = estimate_clock(run, ROBOT, min_distance=1e9)
    assert not fit.determined
    assert fit.offset_se == math.inf and fit.rate_se == math.inf
    assert math.isnan(fit.heading_scale) and math.isnan(fit.distance_scale)
    # forced to fit, the odometry's noise-only wiggles do not match the GT's: no offset
    fit = estimate_clock(run, ROBOT, min_turn=1e-9, min_distance=1e9)
    assert not fit.determined and fit.offset_se == math.inf
    assert math.isfinite(fit.heading_scale)  # the failing value
    # with both channels offered the failing heading channel is dropped, the distance kept
    fit = estimate_clock(run, ROBOT, min_turn=1e-9)
    assert fit.determined and abs(fit.offset - 0.1) < 3 * fit.offset_se
    assert fit.distance_scale == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("offset", [0.05, -0.12])
def test_a_straight_line_with_a_speed_profile_is_determined(offset: float) -> None:
    run, _ = synthetic_run(20, offset, 0.0, duration=15.0, turns=False, ramp=True)
    fit = estimate_clock(run, ROBOT)
    assert fit.determined
    assert abs(fit.offset - offset) < 3 * fit.offset_se
    assert fit.offset_se < 0.01
    assert math.isnan(fit.heading_scale)  # the heading channel was not used
    assert fit.distance_scale == pytest.approx(1.0, abs=0.005)
    assert 1e-3 < fit.distance_rms < 2e-3  # differenced 1 mm noise: 1.4 mm
    assert fit.rate == 0.0 and fit.rate_se == 0.0  # 15 s: the rate is not fitted


def test_straight_line_standard_errors_are_honest_across_seeds() -> None:
    z = []
    for seed in range(40):
        run, _ = synthetic_run(400 + seed, 0.05, 0.0, duration=15.0, turns=False, ramp=True)
        fit = estimate_clock(run, ROBOT)
        z.append((fit.offset - 0.05) / fit.offset_se)
    assert 0.7 <= np.std(z) <= 1.4, z
    assert abs(np.mean(z)) < 0.6


def test_the_distance_scale_absorbs_a_diameter_error() -> None:
    run, _ = synthetic_run(21, 0.03, 0.0, duration=15.0, turns=False, ramp=True)
    fit = estimate_clock(run, ROBOT.with_parameters(left_diameter=0.0848, right_diameter=0.0848))
    assert fit.distance_scale == pytest.approx(0.084 / 0.0848, abs=0.002)
    assert abs(fit.offset - 0.03) < 3 * fit.offset_se


def test_the_rate_is_fitted_automatically_on_runs_of_30_s_or_more() -> None:
    short, _ = synthetic_run(22, 0.02, 1e-3, duration=25.0)
    fit = estimate_clock(short, ROBOT)
    assert fit.rate == 0.0 and fit.rate_se == 0.0
    assert estimate_clock(short, ROBOT, rate=True).rate_se > 0.0
    long, _ = synthetic_run(22, 0.02, 1e-3, duration=35.0)
    fit = estimate_clock(long, ROBOT)
    assert 0.0 < fit.rate_se < 5e-4 and abs(fit.rate - 1e-3) < 3 * fit.rate_se
    fit = estimate_clock(long, ROBOT, rate=False)
    assert fit.rate == 0.0 and fit.rate_se == 0.0


def test_a_single_turn_determines_the_offset_but_not_the_rate() -> None:
    # adapted: rate=True, as the default (rate=None) no longer fits the rate of a 9 s run
    run, _ = synthetic_run(6, 0.02, 0.0, duration=9.0)
    fit = estimate_clock(run, ROBOT, rate=True)
    assert fit.offset_se < 0.01 and abs(fit.offset - 0.02) < 3 * fit.offset_se
    assert fit.rate_se > 3 * estimate_clock(synthetic_run(6, 0.02, 0.0)[0], ROBOT).rate_se
    fit = estimate_clock(run, ROBOT)
    assert fit.rate == 0.0 and fit.rate_se == 0.0
    assert fit.offset_se < 0.01 and abs(fit.offset - 0.02) < 3 * fit.offset_se


@pytest.mark.parametrize("offset", [0.2, -0.2, 0.0])
def test_align_run_recovers_the_encoder_time_truth(offset: float) -> None:
    run, at_rows = synthetic_run(7, offset, 0.0, noise=(0, 0, 0), quantise=False)
    clock = ClockFit(offset, 0.0, 1e-3, 1e-5, 1.0, 0.0, 1)
    al = align_run(run, clock)
    assert isinstance(al, AlignedRun) and al.clock is clock and al.name == "synthetic"
    assert align_run(_Nameless(run.t, run.gt, run.ticks_left, run.ticks_right), clock).name == ""
    k = round(abs(offset) / DT)
    keep = slice(k, None) if offset > 0 else slice(0, run.t.size - k)
    np.testing.assert_array_equal(al.t, run.t[keep])
    want = relative_pose(at_rows[keep][0], at_rows[keep])
    scale = float(np.max(np.abs(want)))
    np.testing.assert_allclose(al.gt, want, rtol=1e-9, atol=1e-9 * scale)
    assert np.array_equal(al.gt[0], np.zeros(3))
    # the ticks are those of the kept rows' cycles: they dead-reckon the aligned GT
    dl, dr = ROBOT.wheel_distances(al.ticks_left, al.ticks_right)
    np.testing.assert_allclose(integrate(dl, dr, ROBOT.wheel_base), al.gt, atol=1e-9 * scale)
    assert check_runs([al])[0] is al


def test_align_run_with_a_rate_interpolates_between_gt_rows() -> None:
    run, at_rows = synthetic_run(8, 0.014, 1e-3, noise=(0, 0, 0), quantise=False)
    al = align_run(run, ClockFit(0.014, 1e-3, 1e-3, 1e-5, 1.0, 0.0, 1))
    # row 0 maps before the first GT sample; the last, 40 s, to GT time 39.946 s
    np.testing.assert_array_equal(al.t, run.t[1:])
    want = relative_pose(at_rows[1], at_rows[1:])
    assert np.max(np.abs(al.gt[:, :2] - want[:, :2])) < 1e-3  # linear interpolation
    err = np.abs(al.gt[:, 2] - want[:, 2])
    assert np.max(err) < 0.02  # where the turn rate steps within a GT interval
    assert np.median(err) < 1e-9  # exact elsewhere: the heading is linear in time
    assert al.ticks_left.size == al.t.size - 1


def test_estimate_then_align_beats_the_unaligned_gt() -> None:
    run, at_rows = synthetic_run(9, 0.2, 1e-3, noise=(0, 0, 0))
    al = align_run(run, estimate_clock(run, ROBOT))
    idx = np.searchsorted(run.t, al.t)
    want = relative_pose(at_rows[idx[0]], at_rows[idx])
    err_aligned = np.max(np.abs(al.gt[:, 2] - want[:, 2]))
    err_raw = np.ptp(run.gt[:, 2] - at_rows[:, 2])
    assert err_raw > 0.1
    assert err_aligned < 0.05 * err_raw


def test_clockfit_as_dict_is_plain() -> None:
    fit = estimate_clock(synthetic_run(10, 0.0, 0.0)[0], ROBOT)
    d = fit.as_dict()
    assert set(d) == {
        *("offset", "rate", "offset_se", "rate_se", "heading_scale", "rms", "n"),
        *("distance_scale", "distance_rms"),
    }
    assert json.loads(json.dumps(d))["n"] == fit.n
    t = np.array([0.0, 10.0])
    np.testing.assert_allclose(fit.encoder_time(t, 0.0), t + fit.offset + fit.rate * t)


def _bad_runs() -> list[tuple[object, str]]:
    run, _ = synthetic_run(11, 0.0, 0.0, duration=8.0)
    t_bad = run.t.copy()
    t_bad[5] = t_bad[4]
    return [
        (object(), "without"),
        (Run(run.t, run.gt[:, :2], run.ticks_left, run.ticks_right), "run.gt"),
        (Run(run.t[:-1], run.gt, run.ticks_left, run.ticks_right), "run.t"),
        (Run(run.t, run.gt, run.ticks_left[:-1], run.ticks_right), "run.ticks_left"),
        (Run(t_bad, run.gt, run.ticks_left, run.ticks_right), "increase"),
        (Run(run.t, run.gt * np.nan, run.ticks_left, run.ticks_right), "finite"),
    ]


def test_a_run_too_short_for_the_offset_search_has_an_unknown_clock() -> None:
    """12 rows (a 4 s turn at 5 Hz has 20): refused before, "long enough for the offset
    search"; undetermined now, as a run that does not move (offset 0, infinite se)."""
    run, _ = synthetic_run(11, 0.0, 0.0, duration=8.0)
    fit = estimate_clock(
        Run(run.t[:12], run.gt[:12], run.ticks_left[:11], run.ticks_right[:11]), ROBOT
    )
    assert (fit.offset, fit.rate, fit.offset_se, fit.rate_se) == (0.0, 0.0, math.inf, math.inf)
    assert math.isfinite(estimate_clock(run, ROBOT).offset_se)


@pytest.mark.parametrize("case", range(6))
def test_bad_runs_are_refused(case: int) -> None:
    run, match = _bad_runs()[case]
    with pytest.raises(OdokitInputError, match=match):
        estimate_clock(run, ROBOT)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lag": 0}, "lag"),
        ({"lag": 2.5}, "lag"),
        ({"lag": True}, "lag"),
        ({"block": 0}, "block"),
        ({"max_offset": -0.1}, "max_offset"),
        ({"min_turn": float("nan")}, "min_turn"),
        ({"min_distance": 0.0}, "min_distance"),
        ({"rate": "yes"}, "rate"),
    ],
)
def test_bad_options_are_refused(kwargs: dict[str, object], match: str) -> None:
    run, _ = synthetic_run(12, 0.0, 0.0, duration=8.0)
    with pytest.raises(OdokitInputError, match=match):
        estimate_clock(run, ROBOT, **kwargs)  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="robot"):
        estimate_clock(run, "robot")


def test_align_run_refuses_a_bad_clock() -> None:
    run, _ = synthetic_run(13, 0.0, 0.0, duration=8.0)
    with pytest.raises(OdokitInputError, match="clock"):
        align_run(run, {"offset": 0.0})  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="clock"):
        align_run(run, ClockFit(math.inf, 0.0, 1.0, 1.0, 1.0, 0.0, 1))
    with pytest.raises(OdokitInputError, match="two encoder rows"):
        align_run(run, ClockFit(100.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1))


def test_epoch_times_give_the_same_clock() -> None:
    """A new user's finding: the same run with its times as epoch seconds (1.6e9) moved the
    offset from 11.8 to -1.9 ms; the fit now runs on times from the first sample."""
    from dataclasses import replace

    from odokit.calibration.clock import estimate_clock
    from odokit.io.optiodom import bundled_set_dirs, read_set

    s = read_set(bundled_set_dirs("circular")[0])
    run = s.runs[2]  # 103 s: the rate is fitted too
    a = estimate_clock(run, s.robot())
    b = estimate_clock(replace(run, t=run.t + 1.6e9), s.robot())
    assert a.rate_se > 0 and abs(a.offset - b.offset) < 1e-5 and abs(a.rate - b.rate) < 1e-6
    assert b.offset_se == pytest.approx(a.offset_se, rel=1e-3)

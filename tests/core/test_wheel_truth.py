"""The wheels against the ground truth (odokit.core.wheel_truth) on synthetic runs: the
ratios equal an independent computation; what real robots do is no alarm (a marker off the
axle on tight circles, a slow robot under a noisy ground truth, a skid-steer's slip, a
clock offset); each mistake is named, degrees at any sampling rate and turn rate; bad
arguments are refused by name; times in ns cost O(N)."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest

from odokit.core.wheel_truth import (
    DISTANCE_BAND,
    TURN_BAND,
    WINDOW,
    check_wheels_against_truth,
    wheel_truth_ratios,
)
from odokit.errors import ImplausibleInputError, OdokitInputError

B = 0.2  # wheel base, m


def drive(
    v: np.ndarray,
    w: np.ndarray,
    dt: float,
    *,
    lever: tuple[float, float] = (0.0, 0.0),
    slip: float = 1.0,
    gt_sd: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Speeds ``v`` (m/s) and wheel turn rates ``w`` (rad/s) per cycle; the body turns
    ``slip`` times what the wheels say (a skid-steer: below 1); the ground truth is a marker
    at ``lever`` (m, body frame) relative to its start, with noise ``gt_sd`` (m and rad)."""
    n = v.size
    dl, dr = (v - w * B / 2) * dt, (v + w * B / 2) * dt
    th = np.r_[0.0, np.cumsum(slip * w * dt)]
    x = np.r_[0.0, np.cumsum(v * dt * np.cos(th[:-1] + slip * w * dt / 2))]
    y = np.r_[0.0, np.cumsum(v * dt * np.sin(th[:-1] + slip * w * dt / 2))]
    lx, ly = lever
    mx, my = x + lx * np.cos(th) - ly * np.sin(th), y + lx * np.sin(th) + ly * np.cos(th)
    gt = np.column_stack([mx - mx[0], my - my[0], th])
    gt[1:] += np.random.default_rng(seed).normal(0.0, gt_sd, (n, 3))
    return np.arange(n + 1) * dt, gt, dl, dr


def square(dt: float = 0.05, speed: float = 0.15, rate: float = 0.9, laps: int = 2):
    """A square of 1 m sides with spot turns, ``laps`` times."""
    side, turn = round(1.0 / speed / dt), round(np.pi / 2 / rate / dt)
    v = np.tile(np.r_[np.full(side, speed), np.zeros(turn)], 4 * laps)
    w = np.tile(np.r_[np.zeros(side), np.full(turn, rate)], 4 * laps)
    return v, w


def loop_ratios(t, gt, dl, dr):  # type: ignore[no-untyped-def]
    """The module's four ratios by a computation of their own: windows in a Python loop."""
    starts = [0]
    for i in range(1, t.size):
        if int((t[i] - t[0]) // WINDOW) != int((t[starts[-1]] - t[0]) // WINDOW):
            starts.append(i)
    edges = starts + ([t.size - 1] if starts[-1] != t.size - 1 else [])
    th = np.unwrap(gt[:, 2])
    mad = np.median(np.abs(np.diff(th, 2) - np.median(np.diff(th, 2))))
    least = max(0.1, 6 * np.sqrt(2) * mad / 0.6745 / np.sqrt(6))  # the truth's turn counts
    num_d = den_d = tot_d = num_t = den_t = tot_t = num_r = den_r = tot_r = 0.0
    for a, b in itertools.pairwise(edges):
        sd = abs(dl[a:b].sum() + dr[a:b].sum()) / 2
        st = (dr[a:b].sum() - dl[a:b].sum()) / B
        gd = float(np.hypot(*(gt[b, :2] - gt[a, :2])))
        if sd >= 0.05 and abs(st) <= 0.2:
            num_d, den_d, tot_d = num_d + gd * sd, den_d + sd * sd, tot_d + sd
        if abs(st) >= 0.1:
            num_t, den_t, tot_t = num_t + (th[b] - th[a]) * st, den_t + st * st, tot_t + abs(st)
        gg = th[b] - th[a]
        if abs(gg) >= least:
            num_r, den_r, tot_r = num_r + gg * st, den_r + gg * gg, tot_r + abs(gg)
    return (
        num_d / den_d if tot_d >= 0.5 else None,
        num_t / den_t if tot_t >= 1.0 else None,
        num_t / den_t if tot_t >= 1.0 else None,  # degrees: the radian heading's own
        num_r / den_r if tot_r >= 1.0 else None,
    )


@pytest.mark.parametrize("dt", [0.05, 0.013, 0.5])
def test_the_ratios_equal_a_loop_of_their_own(dt: float) -> None:
    t, gt, dl, dr = drive(*square(dt), dt, lever=(0.03, -0.02), slip=0.97, gt_sd=1e-3, seed=3)
    got = wheel_truth_ratios(t, gt, dl, dr, B)
    want = loop_ratios(t, gt, dl, dr)
    assert got.distance == pytest.approx(want[0], rel=1e-12)
    assert got.turn == pytest.approx(want[1], rel=1e-12)
    assert got.turn_degrees == pytest.approx(want[2], rel=1e-12)  # a radian heading: the same
    assert got.turn_reverse == pytest.approx(want[3], rel=1e-12)
    assert got.turn == pytest.approx(0.97, abs=0.01) and got.distance == pytest.approx(1, abs=0.02)


@pytest.mark.parametrize(
    ("case", "kw"),
    [
        ("marker 10 cm sideways, circle of 0.2 m", dict(lever=(0.0, 0.10))),
        ("marker 15 cm sideways, circle of 0.2 m", dict(lever=(0.0, 0.15))),
        ("marker 25 cm forward, circle of 0.2 m", dict(lever=(0.25, 0.0))),
        ("skid-steer turning 0.3 of its track", dict(slip=0.3)),
    ],
)
def test_what_real_robots_do_is_no_alarm(case: str, kw: dict[str, object]) -> None:
    """A review's false alarms (ratios 0.495, 1.73, 1.58 with the first version) and a
    skid-steer calibrated as a differential drive (the docs promise 0.3 passes)."""
    dt = 0.05
    circle = (np.full(1200, 0.1), np.full(1200, 0.5))  # 0.2 m radius, 60 s
    v, w = square(dt) if "skid" in case else circle
    t, gt, dl, dr = drive(v, w, dt, **kw)  # type: ignore[arg-type]
    r = check_wheels_against_truth(t, gt, dl, dr, B)
    if "skid" in case:
        assert r.turn == pytest.approx(0.3, abs=0.01) and r.turn > TURN_BAND[0]


def test_a_slow_robot_under_a_noisy_truth_is_no_alarm() -> None:
    """5 mm/s with 5 mm ground-truth noise: no window travels the 5 cm the distance ratio
    needs (the noisy displacement's length is biased up), so none is formed; a spot-turn run
    with 2 mm noise and a 4 % diameter mismatch passes."""
    dt = 0.05
    t, gt, dl, dr = drive(np.full(4000, 0.005), np.zeros(4000), dt, gt_sd=5e-3, seed=1)
    assert wheel_truth_ratios(t, gt, dl, dr, B).distance is None
    v, w = np.zeros(12000), np.full(12000, 0.9)  # 600 s of spot turns
    t, gt, dl, dr = drive(v, w, dt, lever=(0.03, 0.0), gt_sd=2e-3, seed=2)
    check_wheels_against_truth(t, gt, 1.04 * dl, 1.04 * dr, B)


def test_a_clock_offset_is_no_alarm() -> None:
    """Ground truth 0.5 s behind the encoders (within the clock fit's reach): the squares'
    turn ratio stays near 1, a skid-steer's at 0.22 (4.5 times its track) inside the band."""
    dt = 0.05
    for slip in (1.0, 0.22):
        t, gt, dl, dr = drive(*square(dt), dt, slip=slip)
        late = np.r_[np.zeros((10, 3)), gt[:-10]]
        r = check_wheels_against_truth(t, late, dl, dr, B)
        assert r.turn == pytest.approx(slip, rel=0.15)


@pytest.mark.parametrize(
    ("mistake", "expect"),
    [
        ("ticks x2", r"moves 2 times the distance .* an encoder resolution too high"),
        ("ticks x4", r"moves 4 times the distance .* an encoder resolution too high"),
        ("ticks x0.5", r"moves 0\.5 times the distance .* an encoder resolution too low"),
        ("positions in cm", r"moves 100 times the distance .* positions in cm\?"),
        ("degrees at 20 Hz", r"turns 57\.3 times the angle .* headings in degrees\?"),
        ("degrees at 5 Hz, 0.556 rad/s", r"turns 57\.3 times the angle .* headings in degrees"),
        ("degrees at 10 Hz, 0.7 rad/s", r"turns 57\.3 times the angle .* headings in degrees"),
        ("degrees, skid-steer", r"turns 17\.2 times the angle .* headings in degrees"),
        ("swapped", r"turns -1 times the angle .* left and right wheels swapped"),
        ("wheel base x2", r"turns 2 times the angle .* a wheel base not the robot's"),
    ],
)
def test_each_mistake_is_named(mistake: str, expect: str) -> None:
    dt = 0.2 if "5 Hz" in mistake else 0.1 if "10 Hz" in mistake else 0.05
    rate = 0.556 if "0.556" in mistake else 0.7 if "0.7" in mistake else 0.9
    slip = 0.3 if "skid" in mistake else 1.0
    t, gt, dl, dr = drive(*square(dt, rate=rate), dt, slip=slip)
    b = B
    if mistake.startswith("ticks"):
        factor = float(mistake.split("x")[1])
        dl, dr = dl / factor, dr / factor  # the wheels read 1/factor of the distance
    elif mistake == "positions in cm":
        gt[:, :2] *= 100
    elif mistake.startswith("degrees"):
        gt[:, 2] = np.degrees(gt[:, 2])
    elif mistake == "swapped":
        dl, dr = dr, dl
    else:
        b = 2 * B  # the robot file's wheel base twice the real one: the wheels turn half
    with pytest.raises(ImplausibleInputError, match=expect) as info:
        check_wheels_against_truth(t, gt, dl, dr, b)
    assert info.value.quantity in ("truth_distance", "truth_turn")


def weaving_line(dt: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """60 s straight at 0.15 m/s, the heading weaving +-0.06 rad (the December squares')."""
    tt = np.arange(1200) * dt
    return np.full(1200, 0.15), 0.06 * 0.6 * np.cos(0.6 * tt)


def test_a_straight_runs_heading_in_degrees_is_named() -> None:
    """A new user's finding: on a line the wheels turn too little for the forward ratio (0.07
    rad in all), and one such run spoiled a whole calibration (k_left 20 times too large);
    the ground truth turning where the wheels do not names it. In radians: no alarm."""
    t, gt, dl, dr = drive(*weaving_line(), 0.05, gt_sd=1e-3, seed=4)
    r = check_wheels_against_truth(t, gt, dl, dr, B)
    assert r.turn is None and r.turn_reverse is None
    gt[:, 2] = np.degrees(gt[:, 2])
    with pytest.raises(ImplausibleInputError, match="turns where the wheels do not") as info:
        check_wheels_against_truth(t, gt, dl, dr, B)
    assert "headings in degrees?" in str(info.value) and abs(info.value.value) < 0.1


@pytest.mark.parametrize(("seconds", "sd"), [(60, 0.07), (60, 0.1), (300, 0.04)])
def test_a_noisy_radian_heading_is_no_degrees_alarm(seconds: int, sd: float) -> None:
    """A review's finding: white heading noise of 0.07 rad on a straight run reached the
    0.1 rad a window needed to count as the ground truth turning, and 14 of 20 seeds were
    refused as degrees; the threshold now scales with the heading's own noise (from its
    second differences). 10 seeds each, none refused."""
    dt, n = 0.05, int(seconds / 0.05)
    for seed in range(10):
        v, w = np.full(n, 0.15), np.zeros(n)
        t, gt, dl, dr = drive(v, w, dt, gt_sd=sd, seed=seed)
        gt[:, :2] = np.column_stack([np.arange(n + 1) * dt * 0.15, np.zeros(n + 1)])  # 1 mm
        check_wheels_against_truth(t, gt, dl, dr, B)


def test_cumulative_counts_and_x4_decoding_are_named() -> None:
    dt = 0.05
    t, gt, dl, dr = drive(*square(dt), dt)
    with pytest.raises(ImplausibleInputError, match="cumulative tick counts read as increments"):
        check_wheels_against_truth(t, gt, np.cumsum(dl), np.cumsum(dr), B)
    with pytest.raises(ImplausibleInputError, match=r"\(by 4: x4 encoder decoding\?\)"):
        check_wheels_against_truth(t, gt, dl / 4, dr / 4, B)


@pytest.mark.parametrize(
    ("case", "factor", "slip", "expect"),
    [
        ("resolution x0.5 on circles", 0.5, 1.0, r"moves 0\.49\d times the distance the wheels "
         r"give on its arcs and turns 0\.5 times their angle: the wheels read more"),
        ("resolution x4 too high on circles (their windows turn little)", 4.0, 1.0,
         r"moves 3\.88 times the distance the wheels give: .*\(by 4"),
        ("a skid-steer's circles", 1.0, 0.3, None),
        ("a skid-steer's circles, resolution x0.5", 0.5, 0.3, None),
    ],
)  # fmt: skip
def test_circles_alone_tell_a_wrong_resolution_from_a_skid(
    case: str, factor: float, slip: float, expect: str | None
) -> None:
    """A new user's finding: on circles alone (no straight window) a resolution half the
    robot's was no alarm (the turn ratio 0.5 is a skid-steer's too), and a full circle then
    scored 100 % inside (two loops of the wheels to the truth's one). The arcs' distance
    ratio repeating the turn ratio is one scale of the wheels': refused; a skid-steer drives
    the same distance and turns less: not. (A skid-steer with a wrong resolution as well
    looks like neither, and passes: ratios 0.5 and 0.15.)"""
    dt = 0.05
    v, w = np.full(1200, 0.17), np.full(1200, 0.34)  # 0.5 m radius, 60 s
    t, gt, dl, dr = drive(v, w, dt, lever=(0.01, 0.005), slip=slip)
    dl, dr = dl / factor, dr / factor
    if expect is None:
        r = check_wheels_against_truth(t, gt, dl, dr, B)
        assert r.distance is None and r.arc_distance is not None
        return
    with pytest.raises(ImplausibleInputError, match=expect) as info:
        check_wheels_against_truth(t, gt, dl, dr, B)
    assert info.value.quantity == "truth_distance"


def test_a_radian_heading_kept_in_pi_is_no_alarm() -> None:
    dt = 0.05
    t, gt, dl, dr = drive(*square(dt, laps=3), dt)
    gt[:, 2] = np.angle(np.exp(1j * gt[:, 2]))
    r = check_wheels_against_truth(t, gt, dl, dr, B)
    assert r.turn == pytest.approx(1.0, abs=1e-9) and r.turn_degrees is not None
    assert not 10 <= r.turn_degrees <= 100


def test_bad_arguments_are_refused_by_name() -> None:
    dt = 0.05
    t, gt, dl, dr = drive(*square(dt), dt)
    for args, expect in (
        ((t[::-1], gt, dl, dr, B), r"Expected `t` not to decrease, got t\[1\] < t\[0\]"),
        ((t, gt, dl[:-1], dr, B), re.escape("Expected `t` (N + 1,), `gt` (N + 1, 3)")),
        ((t, gt, dl, dr, 0.0), "wheel_base"),
        ((t, np.where(gt == gt[5, 0], np.nan, gt), dl, dr, B), "gt"),
    ):
        with pytest.raises(OdokitInputError, match=expect):
            wheel_truth_ratios(*args)  # type: ignore[arg-type]


def test_times_in_ns_cost_no_more_than_the_samples() -> None:
    """Epoch nanoseconds (1.6e18): the first version asked for one window start per second
    (149 GiB); windows come from the samples now, each sample its own window, none moving
    enough to count: no ratio and no alarm (such times are the ground-truth check's to
    refuse: odokit.core.plausibility.check_truth). In seconds the same run has both."""
    dt = 0.05
    t, gt, dl, dr = drive(*square(dt), dt)
    r = wheel_truth_ratios(1.6e18 + t * 1e9, gt, dl, dr, B)
    assert r.distance is None and r.turn is None
    r = wheel_truth_ratios(1.6e9 + t, gt, dl, dr, B)
    assert r.distance is not None and DISTANCE_BAND[0] < r.distance < DISTANCE_BAND[1]

"""The ground truth's physics check (``odokit.core.plausibility.check_truth``) at the run
readers: the mistakes a new user made with plain CSV runs, each refused in one line naming
the file, the row and the likely mistake; no false alarm on any bundled run or a heading
kept in (-pi, pi]."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from odokit.core.plausibility import check_truth
from odokit.errors import ImplausibleInputError

DT = 0.05


def _run(n: int = 240) -> tuple[np.ndarray, np.ndarray]:
    """A 12 s arc at 0.2 m/s turning 1.3 rad/s (the bundled robot's fastest turn), its heading
    unwrapped, from the origin."""
    t = np.arange(n) * DT
    th = 1.3 * t
    r = 0.2 / 1.3
    gt = np.column_stack([r * np.sin(th), r * (1 - np.cos(th)), th])
    return t, gt


def test_a_plausible_truth_passes_wrapped_or_not() -> None:
    t, gt = _run()
    check_truth(t, gt)
    gt[:, 2] = np.angle(np.exp(1j * gt[:, 2]))  # kept in (-pi, pi]: steps of -2 pi
    check_truth(t, gt)


@pytest.mark.parametrize(
    ("mistake", "expect"),
    [
        ("world frame", "not at the origin: give it relative to the run's start pose"),
        ("ms", "times in ms, us or ns? (give them in seconds)"),
        ("mm", "positions in mm?"),
        ("degrees", "headings in degrees?"),
    ],
)
def test_each_mistake_is_named(mistake: str, expect: str) -> None:
    """Degrees are caught only where the rate read passes 50 rad/s with the steps wrapped: at
    20 Hz a real 0.87-1.32 rad/s (this arc's 1.3, the bundled robot's fastest turns)."""
    t, gt = _run()
    if mistake == "world frame":
        gt = gt + np.array([3.0, -1.5, 1.0])
    elif mistake == "ms":
        t = t * 1e3
    elif mistake == "mm":
        gt[:, :2] *= 1e3
    else:
        gt[:, 2] = np.degrees(gt[:, 2])
    with pytest.raises(ImplausibleInputError, match=re.escape(expect)):
        check_truth(t, gt)


def test_the_command_names_the_file_and_row(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from odokit.cli import main

    t, gt = _run()
    gt[:, :2] *= 1e3  # positions in mm
    rows = np.column_stack([t, gt, np.full(t.size, 30.0), np.full(t.size, 31.0)])
    run = tmp_path / "mm.csv"
    np.savetxt(run, rows, delimiter=",", header="t,x,y,theta,ticks_left,ticks_right", comments="")
    robot = tmp_path / "robot.toml"
    robot.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\n"
        "ticks_per_rev = 2796.8\n[noise]\nk_left = 0.002\nk_right = 0.002\n"
    )
    assert main(["validate", "--csv", str(run), "--robot", str(robot)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{run}: row 3: the ground truth moves at" in err[0]
    assert "positions in mm?" in err[0]


def test_no_false_alarm_on_any_bundled_run() -> None:
    """Every bundled run of both days (their fastest: 0.21 m/s, 1.72 rad/s, starting at the
    origin) passes, read by the readers that now check it."""
    from odokit.io.optiodom import bundled_set_dirs, read_set

    n = sum(
        len(read_set(d).runs) for day in ("2020-12", "2020-06") for d in bundled_set_dirs(day=day)
    )
    assert n == 62 + 102


# the wheels against the ground truth (core.plausibility.check_wheels_against_truth): the
# mistakes no reader can see alone, a wrong encoder resolution, headings in degrees at any
# turn rate, wheels swapped


def _window_ratios(run, robot) -> tuple[float, float, float, float]:  # type: ignore[no-untyped-def]
    """The check's two ratios (distance, turn) and the wheels' total distance and turn, by
    a computation of their own: 1 s windows in a Python loop."""
    t, gt = np.asarray(run.t), np.asarray(run.gt)
    dl, dr = robot.wheel_distances(run.ticks_left, run.ticks_right)
    edges = [0]
    for i in range(1, t.size):
        if t[i] - t[edges[-1]] >= 1.0 - 1e-9:
            edges.append(i)
    edges += [] if edges[-1] == t.size - 1 else [t.size - 1]
    cl, cr = np.r_[0.0, np.cumsum(dl)], np.r_[0.0, np.cumsum(dr)]
    e = np.array(edges)
    ds_w, dth_w = np.abs(np.diff((cl[e] + cr[e]) / 2)), np.diff((cr[e] - cl[e]) / robot.wheel_base)
    ds_g, dth_g = np.hypot(*np.diff(gt[e, :2], axis=0).T), np.diff(np.unwrap(gt[:, 2])[e])
    return (float(ds_g @ ds_w / (ds_w @ ds_w)), float(dth_g @ dth_w / (dth_w @ dth_w)),
            float(ds_w.sum()), float(np.abs(dth_w).sum()))  # fmt: skip


def test_every_bundled_run_agrees_with_its_wheels() -> None:
    """Every bundled run of both days, with its set's nominal robot: distance ratios
    0.98-1.00 (runs driving 0.5 m or more), turn ratios 0.97-1.03 (runs turning 1 rad or
    more), far inside the bands (the numbers the module's comment quotes); each run passes
    the check."""
    from odokit.calibration.runs import check_runs
    from odokit.core.plausibility import AGREE_DISTANCE, AGREE_TURN
    from odokit.io.optiodom import bundled_set_dirs, read_set

    dist, turn = [], []
    for day in ("2020-12", "2020-06"):
        for d in bundled_set_dirs(day=day):
            s = read_set(d)
            check_runs(s.runs, robot=s.robot())
            for r in s.runs:
                rd, rt, total_d, total_t = _window_ratios(r, s.robot())
                dist += [rd] if total_d >= 0.5 else []
                turn += [rt] if total_t >= 1.0 else []
    assert len(dist) > 100 and len(turn) > 100
    assert 0.98 < min(dist) and max(dist) < 1.005
    assert 0.97 < min(turn) and max(turn) < 1.03
    assert AGREE_DISTANCE[0] < 0.9 * min(dist) and max(dist) < 0.9 * AGREE_DISTANCE[1]
    assert AGREE_TURN[0] < 0.9 * min(turn) and max(turn) < 0.9 * AGREE_TURN[1]


@pytest.mark.parametrize(
    ("mistake", "expect"),
    [
        ("ticks", r"the ground truth moves 1\.99 times the distance the wheels give: a "
                  r"wrong encoder resolution \(ticks_per_rev, --ticks-per-rev\)"),
        ("degrees", r"the ground truth turns 56\.7 times the angle the wheels give: headings "
                    r"in degrees\?"),
        ("swapped", r"the ground truth turns -0\.9[89]\d times the angle the wheels give: left "
                    r"and right wheels swapped"),
    ],
)  # fmt: skip
def test_each_disagreement_is_named(
    mistake: str, expect: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A square of the bundled robot (a circle for degrees: its turn rate in degrees is below
    check_truth's rate bound, the square's spot turns are not) written as a plain CSV run
    with one mistake: `calibrate trajectory` and
    `validate` refuse it in one line naming the run and the mistake; the run as it is
    passes."""
    from odokit.cli import main
    from odokit.io.optiodom import bundled_set_dirs, read_set

    s = read_set(bundled_set_dirs("circular" if mistake == "degrees" else "square")[0])
    run = s.runs[0]
    gt, ticks = np.array(run.gt), np.column_stack([run.ticks_left, run.ticks_right])
    tpr = 2796.8
    if mistake == "ticks":
        tpr = 2 * 2796.8  # twice the resolution given: the wheels read half the distance
    elif mistake == "degrees":
        gt[:, 2] = np.degrees(np.unwrap(gt[:, 2]))
    else:
        ticks = ticks[:, ::-1]
    rows = np.column_stack([run.t, gt, np.r_[[[0, 0]], ticks]])
    path = tmp_path / f"{mistake}.csv"
    np.savetxt(path, rows, delimiter=",", header="t,x,y,theta,ticks_left,ticks_right",
               comments="")  # fmt: skip
    geometry = ["--wheel-base", "0.2", "--left-diameter", "0.084", "--right-diameter", "0.084"]
    argv = ["calibrate", "trajectory", "--csv", str(path), *geometry, "--ticks-per-rev", str(tpr)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "`runs[0]`" in err[0] and re.search(expect, err[0]), err
    robot = tmp_path / "robot.toml"
    robot.write_text(
        f"wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\n"
        f"ticks_per_rev = {tpr}\n[noise]\nk_left = 0.002\nk_right = 0.002\n"
    )
    assert main(["validate", "--csv", str(path), "--robot", str(robot)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(expect, err[0]), err

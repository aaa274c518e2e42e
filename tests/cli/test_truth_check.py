"""The ground truth's physics check (``odokit.core.plausibility.check_truth``) at the run
readers: the mistakes a new user made with plain CSV runs, each refused in one line naming
the file, the row and the likely mistake; no false alarm on any bundled run or a heading
kept in (-pi, pi]."""

from __future__ import annotations

import json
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


# the wheels against the ground truth (odokit.core.wheel_truth): the mistakes no reader can
# see alone, here on the bundled runs and through the commands (synthetic runs:
# tests/core/test_wheel_truth.py)


def test_every_bundled_run_agrees_with_its_wheels() -> None:
    """Every bundled run of both days, with its set's nominal robot: distance ratios
    0.98-1.00, turn ratios 0.97-1.03 (the numbers the module docstring quotes), far inside
    the bands; each run passes check_runs with the robot."""
    from odokit.calibration.runs import check_runs
    from odokit.core.wheel_truth import DISTANCE_BAND, TURN_BAND, wheel_truth_ratios
    from odokit.io.optiodom import bundled_set_dirs, read_set

    dist, turn, arcs = [], [], []
    for day in ("2020-12", "2020-06"):
        for d in bundled_set_dirs(day=day):
            s = read_set(d)
            check_runs(s.runs, robot=s.robot())
            for r in s.runs:
                dl, dr = r.wheel_distances(s.robot())
                got = wheel_truth_ratios(r.t, r.gt, dl, dr, s.robot().wheel_base)
                dist += [] if got.distance is None else [got.distance]
                turn += [] if got.turn is None else [got.turn]
                arcs += [] if got.arc_distance is None else [got.arc_distance]
    assert len(dist) > 50 and len(turn) > 100
    assert 0.98 < min(dist) and max(dist) < 1.005
    assert 0.97 < min(turn) and max(turn) < 1.03
    assert len(arcs) > 50 and 0.98 < min(arcs) and max(arcs) < 1.01
    assert DISTANCE_BAND[0] < 0.9 * min(dist) and max(dist) < 0.9 * DISTANCE_BAND[1]
    assert TURN_BAND[0] < 0.9 * min(turn) and max(turn) < 0.9 * TURN_BAND[1]


def _csv(tmp_path: Path, mistake: str) -> tuple[Path, float]:
    """A bundled run (a square; a circle for degrees, whose rate in degrees stays below
    check_truth's bound while the square's spot turns do not) as a plain CSV run with one
    mistake, and the ticks per revolution to give."""
    from odokit.io.optiodom import bundled_set_dirs, read_set

    s = read_set(bundled_set_dirs("circular" if mistake == "degrees" else "square")[0])
    run = s.runs[0]
    gt, ticks = np.array(run.gt), np.column_stack([run.ticks_left, run.ticks_right])
    tpr = 2796.8 * (2 if mistake == "ticks" else 1)  # x2: the wheels read half the distance
    if mistake == "degrees":
        gt[:, 2] = np.degrees(np.unwrap(gt[:, 2]))
    elif mistake == "swapped":
        ticks = ticks[:, ::-1]
    rows = np.column_stack([run.t, gt, np.r_[[[0, 0]], ticks]])
    path = tmp_path / f"{mistake}.csv"
    np.savetxt(path, rows, delimiter=",", header="t,x,y,theta,ticks_left,ticks_right",
               comments="")  # fmt: skip
    return path, tpr


GEOMETRY_FLAGS = ["--wheel-base", "0.2", "--left-diameter", "0.084", "--right-diameter", "0.084"]


def _refusals(tmp_path: Path, capsys: pytest.CaptureFixture[str], mistake: str) -> list[str]:
    """`calibrate trajectory` and `validate` on the run: their stderr lines (exit 2 each)."""
    from odokit.cli import main

    path, tpr = _csv(tmp_path, mistake)
    robot = tmp_path / "robot.toml"
    robot.write_text(
        f"wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\n"
        f"ticks_per_rev = {tpr}\n[noise]\nk_left = 0.002\nk_right = 0.002\n"
    )
    out = []
    for argv in (
        [
            "calibrate",
            "trajectory",
            "--csv",
            str(path),
            *GEOMETRY_FLAGS,
            "--ticks-per-rev",
            str(tpr),
        ],
        ["validate", "--csv", str(path), "--robot", str(robot)],
    ):
        code = main(argv)
        captured = capsys.readouterr()
        out.append((code, captured.err.strip().splitlines()))
    if mistake == "none":
        assert [c for c, _ in out] == [0, 0], out
        return []
    assert [c for c, _ in out] == [2, 2] and all(len(e) == 1 for _, e in out), out
    return [e[0] for _, e in out]


@pytest.mark.parametrize(
    ("mistake", "expect"),
    [
        ("ticks", r"`runs\[0\] \(/.*/ticks\.csv\)`: the ground truth moves 1\.99 times the "
                  r"distance the wheels give: the wheels read less than the ground truth: an "
                  r"encoder resolution too high \(ticks_per_rev, --ticks-per-rev\)"),
        ("degrees", r"`runs\[0\] \(/.*/degrees\.csv\)`: the ground truth turns 5\d\.\d times "
                    r"the angle the wheels give: headings in degrees\? \(give radians\)"),
        ("swapped", r"`runs\[0\] \(/.*/swapped\.csv\)`: the ground truth turns -0\.9\d+ times "
                    r"the angle the wheels give: left and right wheels swapped"),
    ],
)  # fmt: skip
def test_each_disagreement_is_named(
    mistake: str, expect: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`calibrate trajectory` and `validate` refuse each mistake in one line naming the run
    and the mistake."""
    for line in _refusals(tmp_path, capsys, mistake):
        assert re.search(expect, line), line


def test_the_same_run_without_a_mistake_passes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _refusals(tmp_path, capsys, "none") == []


def test_every_calibration_refuses_runs_of_another_robot() -> None:
    """The library's entries that take runs and a robot: the bundled squares with twice the
    encoder resolution (the wheels read half), each refused naming the distance."""
    from dataclasses import replace

    from odokit.calibration.error_fit import fit_error_model
    from odokit.calibration.error_fit.identifiability import check_runs_suffice
    from odokit.calibration.robot import calibrate_robot
    from odokit.calibration.trajectory import calibrate_trajectory
    from odokit.calibration.umbmark import endpoint_errors, umbmark
    from odokit.calibration.validation import validate
    from odokit.core.error_model import WheelNoise
    from odokit.io.optiodom import bundled_set_dirs, read_set

    sets = [read_set(d) for d in bundled_set_dirs("square")]
    runs = sets[0].runs
    wrong = replace(sets[0].robot(), ticks_per_rev=2 * 2796.8)
    for call in (
        lambda: calibrate_trajectory(runs, wrong),
        lambda: fit_error_model(runs, wrong),
        lambda: umbmark(runs, wrong),
        lambda: endpoint_errors(runs, wrong),
        lambda: check_runs_suffice(runs, wrong),
        lambda: validate(
            runs, ["square"] * len(runs), ["a"] * len(runs), wrong, WheelNoise(1e-3, 1e-3)
        ),
        lambda: calibrate_robot({s.set_id: s.runs for s in sets}, wrong),
    ):
        with pytest.raises(ImplausibleInputError, match=r"moves 1\.99 times the distance") as info:
            call()
        assert info.value.quantity == "truth_distance"


def test_a_lever_arm_beyond_any_robot_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A new user's finding: validate put a 5 m end error inside the 95 % region, its GLS
    lever arm (2.6 m) absorbing the error. Turns on the spot whose marker sits 3 m from the
    axle: refused naming the lever arm and --no-lever-arm; with it they are scored."""
    from odokit.cli import main
    from odokit.io.optiodom import bundled_set_dirs, read_set

    s = read_set(bundled_set_dirs("ivanjko")[0])
    files = []
    for i, run in enumerate(r for r in s.runs if abs(r.gt[-1, 2]) > 1.5):
        gt = np.array(run.gt)
        c, sn = np.cos(gt[:, 2]), np.sin(gt[:, 2])
        gt[:, 0] += 3.0 * (c - 1.0)  # a marker 3 m ahead of the axle centre
        gt[:, 1] += 3.0 * sn
        rows = np.column_stack(
            [run.t, gt, np.r_[[[0, 0]], np.column_stack([run.ticks_left, run.ticks_right])]]
        )
        path = tmp_path / f"turn{i}.csv"
        np.savetxt(path, rows, delimiter=",", header="t,x,y,theta,ticks_left,ticks_right",
                   comments="")  # fmt: skip
        files.append(str(path))
    robot = tmp_path / "robot.toml"
    robot.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\n"
        "ticks_per_rev = 2796.8\n[noise]\nk_left = 0.002\nk_right = 0.002\n"
    )
    argv = ["validate", "--csv", *files, "--robot", str(robot), "--json"]
    assert len(files) >= 3 and main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Expected the ground-truth marker within 2 m of the axle" in err[0]
    assert "got a lever arm of 3" in err[0] and "(--no-lever-arm)" in err[0]
    assert main([*argv, "--no-lever-arm"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["settings"]["lever_arm"] is None and len(out["runs"]) == len(files)


def test_a_run_too_short_for_its_clock_has_an_unknown_clock(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A new user's finding: a 4 s spot turn logged at 5 Hz (20 rows) was refused, "Expected
    `run` to be long enough for the offset search", with no file named and no way out. Its
    clock is unknown now (offset 0, infinite standard error, as for a run that does not
    move): calibrated and scored, validate saying how many clocks are unknown."""
    from odokit.calibration.clock import estimate_clock
    from odokit.cli import main
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import read_run_csv

    path, _ = _csv(tmp_path, "none")
    short = tmp_path / "short.csv"
    short.write_text("".join(path.read_text().splitlines(keepends=True)[:12]))
    clock = estimate_clock(read_run_csv(short), DiffDrive(0.2, 0.084, 0.084, 2796.8))
    assert clock.offset == 0.0 and clock.offset_se == float("inf")
    geometry = [*GEOMETRY_FLAGS, "--ticks-per-rev", "2796.8"]
    assert main(["calibrate", "trajectory", "--csv", str(path), str(short), *geometry]) == 0
    robot = tmp_path / "robot.toml"
    robot.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\n"
        "ticks_per_rev = 2796.8\n[noise]\nk_left = 0.002\nk_right = 0.002\n"
    )
    capsys.readouterr()
    assert main(["validate", "--csv", str(path), str(short), "--robot", str(robot)]) == 0
    assert "(removed); 1 undetermined (too short, too still, or failing" in capsys.readouterr().out


def test_runs_that_end_barely_turned_are_no_lever_arm_alarm(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A review's finding: a line alone (ending 0.006 rad from its start heading) gave a GLS
    lever arm of 5 m, the end error over the end heading, and was refused; such an estimate
    is poorly determined and only a well-determined one (beyond 2 m by 2 sd) is refused. Each
    December line of two sets, scored alone, passes."""
    from odokit.calibration.lever_arm import lever_arm_gls, lever_columns
    from odokit.cli import main
    from odokit.io.optiodom import bundled_set_dirs

    robot = tmp_path / "robot.toml"
    robot.write_text(
        "wheel_base = 0.2019\nleft_diameter = 0.08389\nright_diameter = 0.08380\n"
        "ticks_per_rev = 2796.8\n[noise]\nk_left = 0.0006\nk_right = 0.0016\n"
    )
    from odokit.io.optiodom import read_set

    lines = 0
    for d in bundled_set_dirs("ivanjko")[:2]:
        for run in read_set(d).runs:
            f = tmp_path / f"{run.name}.csv"
            ticks = np.column_stack([run.ticks_left, run.ticks_right])
            rows = np.column_stack([run.t, run.gt, np.r_[[[0, 0]], ticks]])
            np.savetxt(f, rows, delimiter=",", header="t,x,y,theta,ticks_left,ticks_right",
                       comments="")  # fmt: skip
            argv = ["validate", "--csv", str(f), "--robot", str(robot), "--json"]
            assert main(argv) == 0, capsys.readouterr().err
            out = json.loads(capsys.readouterr().out)
            lines += out["runs"][0]["kind"] == "line"
    assert lines >= 6
    # the GLS itself: 3 mm of end error on a run ending 1 mrad turned is a 3 m "lever arm"
    e, c = np.array([0.0, 0.003, 0.0]), np.diag([1e-4, 1e-4, 1e-4])
    lever, cov = lever_arm_gls([e], [c], [lever_columns(1e-3)])
    assert np.hypot(*lever) == pytest.approx(3.0, rel=1e-3) and np.sqrt(cov[0, 0]) > 5


def test_a_geometry_the_runs_do_not_determine_is_not_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A new user's finding: from a nominal wheel base half the robot's, `calibrate
    trajectory --write-robot` wrote wheel base 0.125 m whose table said "not determined:
    all three" (exit 0). Refused now, naming them; from the right nominal, written."""
    from odokit.cli import main
    from odokit.io.optiodom import bundled_set_dirs, read_set

    files = []
    for run in read_set(bundled_set_dirs("square")[0]).runs:
        f = tmp_path / f"{run.name}.csv"
        ticks = np.column_stack([run.ticks_left, run.ticks_right])
        np.savetxt(f, np.column_stack([run.t, run.gt, np.r_[[[0, 0]], ticks]]), delimiter=",",
                   header="t,x,y,theta,ticks_left,ticks_right", comments="")  # fmt: skip
        files.append(str(f))
    flags = ["--left-diameter", "0.084", "--right-diameter", "0.084", "--ticks-per-rev", "2796.8"]
    out = tmp_path / "geometry.toml"
    argv = ["calibrate", "trajectory", "--csv", *files, *flags, "--write-robot", str(out)]
    assert main([*argv, "--wheel-base", "0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not writing" in err[0] and not out.exists()
    assert "the runs do not determine left_diameter, right_diameter, wheel_base" in err[0]
    assert main([*argv, "--wheel-base", "0.2"]) == 0 and out.exists()


def test_a_heading_kept_in_pi_gives_the_same_umbmark_and_kinds() -> None:
    """A new user's finding: UMBmark refused squares whose heading is kept in (-pi, pi]
    ("a total turn of 0.061 rad"), and the end errors, the senses and the ivanjko kinds read
    the last heading as the total turn. The same results now as with the heading unwrapped."""
    from dataclasses import replace

    from odokit.calibration.runs import run_kind
    from odokit.calibration.umbmark import endpoint_errors, umbmark
    from odokit.io.optiodom import bundled_set_dirs, read_set

    s = read_set(bundled_set_dirs("square")[0])
    wrapped = [replace(r, gt=np.column_stack([r.gt[:, :2], np.angle(np.exp(1j * r.gt[:, 2]))]))
               for r in s.runs]  # fmt: skip
    assert any(abs(r.gt[-1, 2]) < 0.2 for r in wrapped)  # a square ends near 0 when wrapped
    a, b = umbmark(s.runs, s.robot()).as_dict(), umbmark(wrapped, s.robot()).as_dict()
    assert json.dumps(a) == json.dumps(b) and a["alpha"] != 0
    assert endpoint_errors(wrapped, s.robot()) == pytest.approx(endpoint_errors(s.runs, s.robot()))
    assert [r.sense for r in wrapped] == [r.sense for r in s.runs]
    t = read_set(bundled_set_dirs("ivanjko")[0])
    kinds = [run_kind("ivanjko", r) for r in t.runs]
    spun = [replace(r, gt=np.column_stack([r.gt[:, :2], np.angle(np.exp(1j * r.gt[:, 2]))]))
            for r in t.runs]  # fmt: skip
    assert [run_kind("ivanjko", r) for r in spun] == kinds and "turn" in kinds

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

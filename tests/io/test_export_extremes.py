"""``export ros2-control`` at the extremes of ``--speed`` and ``--rate`` (issue 21, items 6
and 22): one line naming the two options, never ``nan`` in the YAML or all-zero
covariances that export otherwise refuses."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from input_helpers import cli, refused
from odokit.io.example_data import write_example


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("example") / "example"
    write_example(folder)
    return folder / "robot.toml"


@pytest.mark.parametrize(
    ("speed", "rate", "message"),
    [
        ("1e-300", "1e300", r"`speed` / `rate` \(the distance per update, m\).*got speed 1e-300"),
        ("1e300", "1e-300", r"--speed must be in \(0, 20\] m/s .*got 1e\+300"),
        ("500", "50", r"--speed must be in \(0, 20\] m/s \(the robot file's \[limits\]"),
        ("1e-320", "50", r"`speed` 1e-320 m/s and `rate` 50 Hz to give variances > 0"),
    ],
)
def test_extreme_speed_and_rate_name_both_options(
    capsys: pytest.CaptureFixture[str],
    robot: Path,
    tmp_path: Path,
    speed: str,
    rate: str,
    message: str,
) -> None:
    out = tmp_path / "c.yaml"
    args = ["export", "ros2-control", "--robot", str(robot), "-o", str(out)]
    line = refused(capsys, *args, "--speed", speed, "--rate", rate)
    assert re.search(message, line), line
    assert not out.exists()


def test_plausible_speed_and_rate_write_finite_numbers(
    capsys: pytest.CaptureFixture[str], robot: Path, tmp_path: Path
) -> None:
    out = tmp_path / "c.yaml"
    args = ["export", "ros2-control", "--robot", str(robot), "-o", str(out)]
    code, _, err = cli(capsys, *args, "--speed", "0.5", "--rate", "50")
    assert code == 0, err
    text = out.read_text()
    assert "nan" not in text.lower() and "inf" not in text.lower()


def test_the_speed_bound_holds_for_every_drive(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--speed 500` on an Ackermann drive's file wrote covariances 1000 times too large."""
    from odokit.cli import main

    assert main(["example-data", "--drive", "ackermann", str(tmp_path / "c")]) == 0
    capsys.readouterr()
    args = ["export", "ros2-control", "--robot", str(tmp_path / "c" / "robot.toml")]
    line = refused(capsys, *args, "-o", str(tmp_path / "a.yaml"), "--speed", "500")
    assert "--speed must be in (0, 20] m/s" in line

"""Robot files are read strictly (issue 13, cause 4): unknown or mistyped keys are errors,
and a file without ``[noise]`` has no error model, so covariance commands refuse it unless
``--no-noise`` is given."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from input_helpers import (
    GEOMETRY,
    NOISE,
    OPTIODOM_ROBOT,
    ROBOT,
    cli,
    read_all,
    refused,
    write_log,
)
from odokit import dead_reckon
from odokit.errors import OdokitInputError
from odokit.io.optiodom import bundled_set_dirs
from odokit.io.robot_file import NOISE_KEYS, read_robot, write_robot


# ------------------------------------------------------------ 4. robot files, [noise]
def test_a_robot_file_without_noise_has_no_error_model(tmp_path: Path) -> None:
    p = write_robot(tmp_path / "geometry.toml", ROBOT)  # what calibrate trajectory writes
    rf = read_robot(p)
    assert rf.robot == ROBOT and rf.noise is None
    assert read_robot(write_robot(tmp_path / "n.toml", ROBOT, NOISE)).noise == NOISE
    assert NOISE_KEYS == ("k_left", "k_right", "along", "turn_along", "turn_heading")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            GEOMETRY + "wheelbase = 0.3\n",
            r"unknown key\(s\) 'wheelbase' in the robot file \(known: ",
        ),
        (GEOMETRY + "[noise]\nkleft = 0.001\nk_right = 0.001\n", r"'kleft' in the \[noise\]"),
        (
            GEOMETRY + "[noise]\nk_left = true\nk_right = 0.001\n",
            r"`noise.k_left` must be a finite",
        ),
        (GEOMETRY + "[noise]\nk_left = '0.1'\nk_right = 0.001\n", r"`noise.k_left` must be a"),
        (GEOMETRY + "[noise]\nk_left = 0.001\n", r"\[noise\] lacks k_right; calibrate the robot"),
        (GEOMETRY + "[noise]\n", r"\[noise\] lacks k_left, k_right"),
        (GEOMETRY + "[noise]\nk_left = -0.1\nk_right = 0.0\n", r"\[noise\]: Expected `k_left`"),
        (GEOMETRY + "noise = 3\n", r"`noise` must be a table"),
        (GEOMETRY.replace("0.3", "true"), r"`wheel_base` must be a finite number, got True"),
        (GEOMETRY + "[geometry]\nx = 1\n", r"unknown key\(s\) 'geometry'"),
        (GEOMETRY.replace("1000", "nan"), r"`ticks_per_rev` must be a finite number"),
    ],
)
def test_unknown_or_mistyped_robot_keys_are_errors(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "robot.toml"
    p.write_text(text)
    with pytest.raises(OdokitInputError, match=match) as info:
        read_robot(p)
    assert str(p) in str(info.value)


def test_unknown_key_names_the_known_keys(tmp_path: Path) -> None:
    p = tmp_path / "robot.toml"
    p.write_text(GEOMETRY + "[noise]\nkleft = 0.001\n")
    known = r"\(known: k_left, k_right, along, turn_along, turn_heading\)"
    with pytest.raises(OdokitInputError, match=known):
        read_robot(p)


def test_robot_file_encoding(tmp_path: Path) -> None:
    p = tmp_path / "robot.toml"
    p.write_bytes(b"\xef\xbb\xbf" + GEOMETRY.encode())  # a byte-order mark is fine
    assert read_robot(p).robot == ROBOT
    p.write_bytes(GEOMETRY.encode() + b"# caf\xe9\n")  # Latin-1
    with pytest.raises(OdokitInputError, match="not UTF-8 text"):
        read_robot(p)


@pytest.fixture()
def geometry_only(tmp_path: Path) -> Path:
    return write_robot(tmp_path / "geometry.toml", ROBOT)


@pytest.fixture()
def log(tmp_path: Path) -> Path:
    rows = [f"{0.1 * i:.1f},{10 + i % 3},{11 + i % 2}" for i in range(20)]
    return write_log(tmp_path / "log.csv", rows)


@pytest.fixture()
def fixes(tmp_path: Path) -> Path:
    p = tmp_path / "fixes.csv"
    p.write_text("t,x,y,var_x,var_y\n1.0,0.1,0.0,1e-4,1e-4\n")
    return p


def refusal_commands(tmp: Path, robot: Path, log: Path, fixes: Path) -> dict[str, list[str]]:
    r = ["--robot", str(robot)]
    return {
        "dead-reckon": ["dead-reckon", str(log), *r, "-o", str(tmp / "o.csv")],
        "filter": ["filter", str(log), *r, "--fixes", str(fixes), "-o", str(tmp / "f.csv")],
        "predict": ["predict", *r, "--move", "1,1"],
        "simulate": [
            "simulate",
            *r,
            "--move",
            "1,1",
            "--runs",
            "10",
            "--partitions",
            "2",
            "--seed",
            "1",
        ],
        "plot": ["plot", "path", str(log), *r, "-o", str(tmp / "p.png")],
        "ros-odometry": ["ros-odometry", str(log), "-o", str(tmp / "o.bag"), *r],
    }


@pytest.mark.parametrize(
    "command", ["dead-reckon", "filter", "predict", "simulate", "plot", "ros-odometry"]
)
def test_covariance_commands_refuse_a_robot_without_noise(
    command: str,
    tmp_path: Path,
    geometry_only: Path,
    log: Path,
    fixes: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    args = refusal_commands(tmp_path, geometry_only, log, fixes)[command]
    line = refused(capsys, *args)
    assert f"{geometry_only}: the robot file has no [noise] table" in line
    assert f"odokit {command} cannot compute the covariance" in line
    assert "odokit calibrate robot --optiodom DIR ... -o FILE" in line
    assert "--no-noise" in line
    assert not (tmp_path / "o.csv").exists() and not (tmp_path / "f.csv").exists()


def test_no_noise_gives_the_covariance_without_wheel_noise(
    tmp_path: Path, geometry_only: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "o.csv"
    code, _, err = cli(
        capsys, "dead-reckon", str(log), "--robot", str(geometry_only), "-o", str(out),
        "--no-noise", "--no-progress",
    )  # fmt: skip
    assert code == 0, err
    got = np.loadtxt(out, delimiter=",", skiprows=1)
    ticks = read_all(log)
    ref = dead_reckon(*ROBOT.wheel_distances(ticks[:, 1], ticks[:, 2]), ROBOT.wheel_base)
    np.testing.assert_allclose(got[:, 1:4], ref.poses[1:], rtol=0, atol=1e-12)
    assert np.all(got[:, 4:] == 0.0) and got[-1, 1] > 0.01


def test_predict_with_a_robot_without_noise(
    geometry_only: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    r = ["predict", "--robot", str(geometry_only), "--move", "3,1", "--json"]
    code, out, _ = cli(capsys, *r, "--k-left", "0.003", "--k-right", "0.002")  # flags win
    assert code == 0
    assert '"cov": [[' in out
    code, out, _ = cli(capsys, *r, "--no-noise")
    assert code == 0 and "[0.0, 0.0, 0.0]" in out
    assert "contradict" in refused(capsys, *r, "--no-noise", "--k-left", "0.003")
    # only one flag: the other is not in the file
    assert "has no [noise] table" in refused(capsys, *r, "--k-left", "0.003")


def test_calibrate_reads_a_robot_without_noise(
    geometry_only: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = str(bundled_set_dirs("square")[0])
    robot = write_robot(geometry_only.with_name("optiodom.toml"), OPTIODOM_ROBOT)
    code, _, err = cli(capsys, "calibrate", "umbmark", "--optiodom", d, "--robot", str(robot))
    assert code == 0, err


def test_plot_umbmark_does_not_need_noise(
    tmp_path: Path, geometry_only: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    d, e = (str(p) for p in bundled_set_dirs("square")[:2])
    out = tmp_path / "u.png"
    robot = write_robot(geometry_only.with_name("optiodom.toml"), OPTIODOM_ROBOT)
    code, _, err = cli(capsys, "plot", "umbmark", "--optiodom", d, e, "--robot", str(robot),
                       "-o", str(out))  # fmt: skip
    assert code == 0, err
    assert out.stat().st_size > 1000

"""``odokit export ros2-control`` (read back with PyYAML: the geometry reproduces the
calibrated odometry; the covariances are the error model's) and ``odokit example-data``
(its files are accepted by dead-reckon, filter and ros-odometry)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from odokit.cli import main
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.error_model import WheelNoise
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError
from odokit.io.ros2_control import diff_drive_parameters, geometry, to_yaml

yaml = pytest.importorskip("yaml")

CALIBRATED = DiffDrive(0.2013, 0.08412, 0.08371, 2796.8)
NOMINAL = DiffDrive(0.2, 0.084, 0.084, 2796.8)
NOISE = WheelNoise(1.5e-3, 2.1e-3)


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def robot(tmp_path: Path) -> Path:
    from odokit.io.robot_file import write_robot

    return write_robot(tmp_path / "robot.toml", CALIBRATED, NOISE)


def _params(path: Path) -> dict[str, object]:
    doc = yaml.safe_load(path.read_text())
    assert list(doc) == ["diff_drive_controller"]
    p: dict[str, object] = doc["diff_drive_controller"]["ros__parameters"]
    return p


def _log(tmp_path: Path) -> tuple[Path, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(5)
    n = 500
    tl = rng.integers(10, 40, n)
    tr = rng.integers(10, 40, n)
    rows = ["t,ticks_left,ticks_right"] + [
        f"{0.05 * (k + 1):.2f},{a},{b}" for k, (a, b) in enumerate(zip(tl, tr, strict=True))
    ]
    log = tmp_path / "log.csv"
    log.write_text("\n".join(rows) + "\n")
    return log, tl.astype(float), tr.astype(float)


def test_export_reproduces_the_calibrated_odometry(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "diff_drive.yaml"
    code, stdout, err = _run(
        capsys,
        "export",
        "ros2-control",
        "--robot",
        str(robot),
        "-o",
        str(out),
        "--speed",
        "0.4",
        "--rate",
        "20",
    )
    assert code == 0 and err == "" and "wrote diff_drive_controller parameters" in stdout
    p = _params(out)
    assert p["left_wheel_names"] == ["left_wheel_joint"]
    assert p["right_wheel_names"] == ["right_wheel_joint"]
    assert p["publish_rate"] == 20.0 and p["wheel_separation_multiplier"] == 1.0
    assert p["wheel_radius"] == pytest.approx((0.08412 + 0.08371) / 4, rel=1e-15)
    # the controller's geometry: multiplier * value
    base = float(p["wheel_separation_multiplier"]) * float(p["wheel_separation"])  # type: ignore[arg-type]
    rl = float(p["left_wheel_radius_multiplier"]) * float(p["wheel_radius"])  # type: ignore[arg-type]
    rr = float(p["right_wheel_radius_multiplier"]) * float(p["wheel_radius"])  # type: ignore[arg-type]
    log, tl, tr = _log(tmp_path)
    traj = tmp_path / "traj.csv"
    code, _, err = _run(
        capsys, "dead-reckon", str(log), "--robot", str(robot), "-o", str(traj), "--no-progress"
    )
    assert code == 0, err
    odokit_poses = np.loadtxt(traj, delimiter=",", skiprows=1)[:, 1:4]
    rad = 2 * np.pi / 2796.8  # a ROS joint position is the wheel angle
    ros = dead_reckon(tl * rad * rl, tr * rad * rr, base)
    np.testing.assert_allclose(ros.poses[1:], odokit_poses, rtol=0, atol=1e-12)
    assert np.hypot(*odokit_poses[-1, :2]) > 1.0  # the log goes somewhere


def test_export_covariances(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "dd.yaml"
    assert _run(capsys, "export", "ros2-control", "--robot", str(robot), "-o", str(out))[0] == 0
    p = _params(out)
    pose, tw = p["pose_covariance_diagonal"], p["twist_covariance_diagonal"]
    assert isinstance(pose, list) and isinstance(tw, list)
    assert all(isinstance(v, float) for v in pose + tw)  # 1e-06 would be a YAML 1.1 string
    d, dt, b = 0.5 / 50, 1 / 50, 0.2013  # default 0.5 m/s and 50 Hz: 1 cm per update
    k2 = 1.5e-3**2 + 2.1e-3**2
    # straight line, wheel errors white along the distance (Chong & Kleeman eq. 4)
    var_th = k2 * d / b**2
    np.testing.assert_allclose(
        pose,
        [k2 * d / 4, var_th * d**2 / 3, 1e6, 1e6, 1e6, var_th],
        rtol=5e-6,  # 6 significant digits
    )
    np.testing.assert_allclose(
        tw,
        [k2 * d / 4 / dt**2, 1e6, 1e6, 1e6, 1e6, var_th / dt**2],
        rtol=5e-6,  # 6 significant digits
    )
    text = out.read_text()
    assert "A constant covariance\n# is a compromise" in text and "odokit ros-odometry" in text
    assert "0.5 m/s" in text and "50 Hz" in text


def test_export_with_nominal(tmp_path: Path) -> None:
    par = diff_drive_parameters(CALIBRATED, NOISE, nominal=NOMINAL, left_joint="l", right_joint="r")
    assert (par.wheel_separation, par.wheel_radius) == (0.2, 0.042)
    assert par.wheel_separation_multiplier == pytest.approx(1.0065, rel=1e-12)
    assert par.left_wheel_radius_multiplier == pytest.approx(0.08412 / 0.084, rel=1e-12)
    np.testing.assert_allclose(geometry(par), (0.2013, 0.04206, 0.041855), rtol=1e-14)
    p = yaml.safe_load(to_yaml(par, controller="base"))["base"]["ros__parameters"]
    assert p["left_wheel_names"] == ["l"] and p["right_wheel_radius_multiplier"] == pytest.approx(
        0.08371 / 0.084, rel=1e-15
    )


def test_export_refusals(tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from odokit.io.robot_file import write_robot

    bare = write_robot(tmp_path / "bare.toml", CALIBRATED)
    out = tmp_path / "dd.yaml"
    base = ["export", "ros2-control", "-o", str(out)]
    code, stdout, err = _run(capsys, *base, "--robot", str(bare))
    assert code == 2 and stdout == "" and err.count("\n") == 1 and "no error model" in err
    code, _, err = _run(capsys, *base, "--robot", str(robot), "--speed", "0")
    assert code == 2 and "--speed must be in (0, 20] m/s" in err and not out.exists()
    mine = tmp_path / "mine.yaml"
    mine.write_text("my: config\n")
    code, _, err = _run(
        capsys, "export", "ros2-control", "-o", str(mine), "--robot", str(robot), "--force"
    )
    assert code == 2 and "not an earlier odokit export" in err
    assert mine.read_text() == "my: config\n"
    assert _run(capsys, *base, "--robot", str(robot))[0] == 0
    code, _, err = _run(capsys, *base, "--robot", str(robot))
    assert code == 2 and "exists; pass --force" in err
    assert _run(capsys, *base, "--robot", str(robot), "--rate", "100", "--force")[0] == 0
    assert _params(out)["publish_rate"] == 100.0
    with pytest.raises(OdokitInputError, match="`rate` > 0"):
        diff_drive_parameters(CALIBRATED, NOISE, rate=float("inf"))


# ------------------------------------------------------------------ example-data
def test_example_data_runs_the_readme_commands(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from odokit.io.optiodom import bundled_set_dirs, read_set

    d = tmp_path / "example"
    code, out, err = _run(capsys, "example-data", str(d), "--json")
    assert code == 0 and err == ""
    ex = json.loads(out)
    run = read_set(bundled_set_dirs("square")[0]).runs[0]
    assert ex["run"] == run.name and ex["samples"] == run.ticks_left.size
    robot = str(d / "robot.toml")
    traj = tmp_path / "traj.csv"
    code, _, err = _run(
        capsys, "dead-reckon", ex["log"], "--robot", robot, "-o", str(traj), "--no-progress"
    )
    assert code == 0, err
    poses = np.loadtxt(traj, delimiter=",", skiprows=1)
    assert poses.shape[0] == run.ticks_left.size + 1
    ref = dead_reckon(*NOMINAL.wheel_distances(run.ticks_left, run.ticks_right), 0.2, 2e-3, 2e-3)
    np.testing.assert_allclose(poses[-1, 1:4], ref.pose, atol=1e-12)
    assert np.hypot(*(ref.pose[:2] - run.gt[-1, :2])) < 0.3  # a real run: close to the truth
    code, out, err = _run(
        capsys,
        "filter",
        ex["log"],
        "--robot",
        robot,
        "--fixes",
        ex["fixes"],
        "-o",
        str(tmp_path / "f.csv"),
        "--json",
    )
    assert code == 0, err
    n_fixes = len((d / "fixes.csv").read_text().splitlines()) - 1
    assert (
        n_fixes == int((run.t[-1] - run.t[0]) // 5) and json.loads(out)["fixes_applied"] == n_fixes
    )
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader

    code, _, err = _run(
        capsys, "ros-odometry", ex["bag"], "-o", str(tmp_path / "odom"), "--robot", robot
    )
    assert code == 0, err
    with AnyReader([tmp_path / "odom"]) as reader:
        conns = [c for c in reader.connections if c.topic == "/odom"]
        *_, (conn, _, raw) = reader.messages(connections=conns)
        m = reader.deserialize(raw, conn.msgtype)
    p = m.pose.pose.position
    np.testing.assert_allclose([p.x, p.y], ref.pose[:2], atol=1e-9)


def test_example_data_refuses_to_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = tmp_path / "ex"
    assert _run(capsys, "example-data", str(d))[0] == 0
    code, _, err = _run(capsys, "example-data", str(d))
    assert code == 2 and "exists; pass --force" in err
    assert _run(capsys, "example-data", str(d), "--force")[0] == 0
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    code, out, err = _run(capsys, "example-data", str(other), "--force")
    assert code == 2 and out == "" and "not an earlier odokit example-data folder" in err
    assert (other / "notes.txt").read_text() == "keep"

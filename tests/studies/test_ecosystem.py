"""Logs in, trajectories out, robot files, ROS bags round trip, the demo report."""

from __future__ import annotations

import json
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest

from odokit import DiffDrive, WheelNoise, dead_reckon
from odokit.cli import main
from odokit.io.robot_file import read_robot, write_robot

ROBOT = DiffDrive(0.3, 0.1, 0.102, 1000.0)
NOISE = WheelNoise(0.002, 0.003)


@pytest.fixture()
def robot_file(tmp_path: Path) -> Path:
    return write_robot(tmp_path / "robot.toml", ROBOT, NOISE)


def make_log(path: Path, n: int = 3000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    tl = np.round(20 + 5 * rng.standard_normal(n))
    tr = np.round(21 + 5 * rng.standard_normal(n))
    t = np.arange(n) * 0.02
    with path.open("w") as fh:
        fh.write("t,ticks_left,ticks_right,other\n")
        for row in zip(t, tl, tr, strict=True):
            fh.write(f"{row[0]:.3f},{row[1]:.0f},{row[2]:.0f},7\n")
    return tl, tr


def test_robot_file_round_trip(robot_file: Path) -> None:
    rf = read_robot(robot_file)
    assert rf.robot == ROBOT and rf.noise == NOISE
    with pytest.raises(ValueError, match="exists; pass --force"):
        write_robot(robot_file, ROBOT)
    robot_file.write_text("wheel_base = 0.3\n")
    with pytest.raises(ValueError, match="lacks left_diameter, right_diameter, ticks_per_rev"):
        read_robot(robot_file)


@pytest.mark.parametrize("ext", [".csv", ".npz", ".tum"])
def test_dead_reckon_log(
    tmp_path: Path, robot_file: Path, ext: str, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "log.csv"
    tl, tr = make_log(log)
    out = tmp_path / f"traj{ext}"
    assert (
        main(
            [
                "dead-reckon",
                str(log),
                "--robot",
                str(robot_file),
                "-o",
                str(out),
                "--chunk-rows",
                "700",
                "--no-progress",
            ]
        )
        == 0
    )
    dl, dr = ROBOT.wheel_distances(tl, tr)
    ref = dead_reckon(dl, dr, ROBOT.wheel_base, NOISE.k_left, NOISE.k_right)
    if ext == ".csv":
        got = np.loadtxt(out, delimiter=",", skiprows=1)
        np.testing.assert_allclose(got[:, 1:4], ref.poses[1:], rtol=0, atol=1e-12)
        np.testing.assert_allclose(got[:, 4], ref.covs[1:, 0, 0], rtol=1e-12)
        np.testing.assert_allclose(got[:, 9], ref.covs[1:, 2, 2], rtol=1e-12)
    elif ext == ".npz":
        z = np.load(out)
        np.testing.assert_allclose(z["covs"], ref.covs[1:], rtol=1e-12, atol=1e-20)
        assert z["t"].shape == (3000,)
    else:
        got = np.loadtxt(out)
        assert got.shape == (3000, 8)
        yaw = 2 * np.arctan2(got[:, 6], got[:, 7])
        np.testing.assert_allclose(np.exp(1j * yaw), np.exp(1j * ref.poses[1:, 2]), atol=1e-12)
    assert main(["dead-reckon", str(log), "--robot", str(robot_file), "-o", str(out)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err


def test_streaming_is_bounded_in_memory(tmp_path: Path, robot_file: Path) -> None:
    """The log is read in chunks: peak memory does not grow with the log's length."""
    import tracemalloc

    peaks = []
    for n in (20_000, 80_000):
        log = tmp_path / f"log{n}.csv"
        make_log(log, n=n)
        tracemalloc.start()
        main(
            [
                "dead-reckon",
                str(log),
                "--robot",
                str(robot_file),
                "-o",
                str(tmp_path / f"o{n}.csv"),
                "--chunk-rows",
                "2000",
                "--no-progress",
            ]
        )
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert peaks[1] < 1.3 * peaks[0]  # four times the log, about the same peak
    assert peaks[1] < 80_000 * 12 * 8 / 2  # well below holding the whole history


def test_ros_round_trip(
    tmp_path: Path, robot_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("rosbags")
    from odokit.io.rosbag import JointLog
    from odokit.io.rosbag_write import write_joint_states

    rng = np.random.default_rng(3)
    n = 400
    t = 10.0 + np.arange(n) * 0.05
    left = np.cumsum(np.abs(0.3 + 0.05 * rng.standard_normal(n)))
    right = np.cumsum(np.abs(0.32 + 0.05 * rng.standard_normal(n)))
    for name in ("in.bag", "in_ros2"):
        bag = write_joint_states(tmp_path / name, JointLog(t, left, right), "wl", "wr")
        out = tmp_path / ("out.bag" if name.endswith(".bag") else "out_ros2")
        assert (
            main(
                [
                    "ros-odometry",
                    str(bag),
                    str(out),
                    "--robot",
                    str(robot_file),
                    "--left-joint",
                    "wl",
                    "--right-joint",
                    "wr",
                ]
            )
            == 0
        )
        from rosbags.highlevel import AnyReader

        poses, covs, twists, tcovs = [], [], [], []
        with AnyReader([out]) as reader:
            odom = [c for c in reader.connections if c.topic == "/odom"]  # not /tf
            for conn, _, raw in reader.messages(connections=odom):
                m = reader.deserialize(raw, conn.msgtype)
                twists.append([m.twist.twist.linear.x, m.twist.twist.angular.z])
                tcovs.append(np.asarray(m.twist.covariance).reshape(6, 6))
                q = m.pose.pose.orientation
                poses.append(
                    [m.pose.pose.position.x, m.pose.pose.position.y, 2 * np.arctan2(q.z, q.w)]
                )
                covs.append(np.asarray(m.pose.covariance).reshape(6, 6))
        ref = dead_reckon(np.diff(left) * 0.05, np.diff(right) * 0.051, 0.3, 0.002, 0.003)
        p = np.array(poses)
        np.testing.assert_allclose(p[:, :2], ref.poses[:, :2], atol=1e-12)
        np.testing.assert_allclose(np.exp(1j * p[:, 2]), np.exp(1j * ref.poses[:, 2]), atol=1e-12)
        c = np.array(covs)[:, [0, 1, 5]][:, :, [0, 1, 5]]
        np.testing.assert_allclose(c, ref.covs, rtol=1e-12, atol=1e-20)
        assert np.all(np.array(covs)[:, 2, 2] == 1e6)
        # the twist: as the online estimator gives it over each interval
        from odokit.core.online import OdometryEstimator

        est = OdometryEstimator(ROBOT, NOISE)
        assert tcovs[0][0, 0] == -1.0
        for k in range(1, 6):
            est.update_distances(
                0.05, (left[k] - left[k - 1]) * 0.05, (right[k] - right[k - 1]) * 0.051
            )
            np.testing.assert_allclose(twists[k], est.twist, rtol=1e-6)
            np.testing.assert_allclose(tcovs[k][np.ix_([0, 5], [0, 5])], est.twist_cov, rtol=1e-6)
    capsys.readouterr()


def test_calibrate_write_robot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from odokit.io.optiodom import bundled_set_dirs

    d = str(bundled_set_dirs("square")[0])
    out = tmp_path / "cal.toml"
    assert (
        main(["calibrate", "trajectory", "--optiodom", d, "--write-robot", str(out), "--json"]) == 0
    )
    res = json.loads(capsys.readouterr().out)
    assert read_robot(out).robot.wheel_base == res["wheel_base"]
    assert main(["calibrate", "umbmark", "--optiodom", d, "--write-robot", str(out)]) == 2
    assert "exists; pass --force" in capsys.readouterr().err


def test_demo_report(
    early: dict[str, Future[tuple[Path, int]]], capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    # docs/cli.md's commands (conftest.py), among them `odokit demo -o odokit-report`: out =
    # their folder / "odokit-report", status its exit status
    out, status = early["demo"].result()
    assert status == 0
    md = (out / "report.md").read_text()
    for fig in ("dead_reckoning", "umbmark", "trajectories", "noise_fit", "montecarlo"):
        assert (out / f"{fig}.png").stat().st_size > 5000 and f"({fig}.png)" in md
    assert "Trajectory calibration beats UMBmark by 45%" in md
    assert main(["demo", "--out", str(out)]) == 2  # not overwritten without --force
    assert "pass --force" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["path", "covariance", "umbmark", "trajectories", "montecarlo"])
def test_plot_command(
    kind: str, tmp_path: Path, robot_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    from odokit.io.optiodom import bundled_set_dirs

    log = tmp_path / "log.csv"
    make_log(log, n=500)
    args = {
        "path": [str(log), "--robot", str(robot_file)],
        "covariance": [str(log), "--robot", str(robot_file)],
        "umbmark": ["--optiodom", *map(str, bundled_set_dirs("square")[:2])],
        "trajectories": ["--optiodom", str(bundled_set_dirs("ivanjko")[0])],
        "montecarlo": [
            "--wheel-base",
            "0.4",
            "--k-left",
            "0.01",
            "--move",
            "3,1",
            "--runs",
            "300",
            "--partitions",
            "20",
        ],
    }[kind]
    out = tmp_path / "fig.png"
    assert main(["plot", kind, *args, "-o", str(out)]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG" and out.stat().st_size > 5000
    assert main(["plot", kind, *args, "-o", str(out)]) == 2
    assert "pass --force" in capsys.readouterr().err


def test_robot_file_for_predict_and_calibrate(
    tmp_path: Path, robot_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["predict", "--robot", str(robot_file), "--move", "3,1", "--json"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert (
        main(
            [
                "predict",
                "--wheel-base",
                "0.3",
                "--k-left",
                "0.002",
                "--k-right",
                "0.003",
                "--move",
                "3,1",
                "--json",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out) == a
    assert main(["predict", "--move", "3,1"]) == 2
    assert "give --wheel-base B or --robot FILE" in capsys.readouterr().err

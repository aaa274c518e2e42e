"""ROS bags as real robots record them, written here with rosbags itself (not odokit's
writer): stamps to the nanosecond, other joints on the topic, velocity-only JointState,
several topics, wrapped positions, messages out of order, /tf (the bags' writer and
reader: ros_bags.py; the ROS node's functions: test_ros_node.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")


from odokit.errors import OdokitInputError
from odokit.io import ros_messages as rm
from odokit.io.robot_file import write_robot
from odokit.io.rosbag import read_joint_states
from odokit.io.rosbag_write import write_odometry
from ros_bags import (
    NOISE,
    NS,
    ROBOT,
    T0,
    in_bag,
    motion,
    odometry,
    plain,
    poses,
    read_output,
    reference,
    run_cli,
    same_angle,
    write_bag,
)


@pytest.fixture
def robot(tmp_path: Path) -> Path:
    return write_robot(tmp_path / "robot.toml", ROBOT, NOISE)


@pytest.fixture(params=["ros1", "sqlite3", "mcap"])
def fmt(request: pytest.FixtureRequest) -> str:
    """The input bag's format: ROS 1, ROS 2 sqlite3, ROS 2 mcap."""
    kind: str = request.param
    return kind


# ------------------------------------------------------------------ stamps and /tf
@pytest.mark.parametrize("kind", ["ros1.bag", "sqlite3", "mcap"])
def test_stamps_exact_and_tf(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], kind: str
) -> None:
    stamps, left, right = motion()
    storage = "mcap" if kind == "mcap" else "sqlite3"
    bag = write_bag(tmp_path / f"in_{kind}", plain(stamps, left, right), storage)
    out = tmp_path / ("out.bag" if kind.endswith(".bag") else "out")
    extra = [] if kind.endswith(".bag") else ["--storage", storage]
    res = odometry(capsys, bag, robot, out, *extra)
    assert res["odometry"] == res["tf"] == stamps.size and res["source"] == "position"
    assert (res["skipped"], res["reordered"], res["duplicates"]) == (0, 0, 0)
    msgs = read_output(out)
    assert sorted(msgs) == ["/odom", "/tf"]
    odom, tf = msgs["/odom"], msgs["/tf"]
    header = [rm.stamp_ns(m.header.stamp) for _, m in odom]
    assert header == [int(s) for s in stamps]  # to the nanosecond
    assert [t for t, _ in odom] == header  # log time = header stamp
    assert [t for t, _ in tf] == header
    assert [rm.stamp_ns(m.transforms[0].header.stamp) for _, m in tf] == header
    assert all(len(m.transforms) == 1 for _, m in tf)
    assert {(m.transforms[0].header.frame_id, m.transforms[0].child_frame_id) for _, m in tf} == {
        ("odom", "base_link")
    }
    assert {(m.header.frame_id, m.child_frame_id) for _, m in odom} == {("odom", "base_link")}
    ref = reference(left, right)
    p_odom, p_tf = poses(odom), poses(tf)
    np.testing.assert_array_equal(p_tf, p_odom)  # the same pose, bit for bit
    np.testing.assert_allclose(p_odom[:, :2], ref.poses[:, :2], atol=1e-12)
    same_angle(p_odom[:, 2], ref.poses[:, 2])
    c = np.array([np.asarray(m.pose.covariance).reshape(6, 6) for _, m in odom])
    np.testing.assert_allclose(c[:, [0, 1, 5]][:, :, [0, 1, 5]], ref.covs, rtol=1e-12, atol=1e-20)
    if kind.endswith(".bag"):  # ROS 1: seq filled
        assert [m.header.seq for _, m in odom] == list(range(stamps.size))
        assert [m.transforms[0].header.seq for _, m in tf] == list(range(stamps.size))
    else:
        meta = (out / "metadata.yaml").read_text()
        assert f"storage_identifier: {storage}" in meta


def test_output_options(tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stamps, left, right = motion(20)
    bag = write_bag(tmp_path / "in", plain(stamps, left, right))
    out = tmp_path / "out"
    odometry(
        capsys,
        bag,
        robot,
        out,
        "--frame-id",
        "world",
        "--child-frame-id",
        "robot",
        "--odom-topic",
        "/wheel/odom",
        "--tf-topic",
        "/tf_wheels",
        "--unobserved-variance",
        "1000",
    )
    msgs = read_output(out)
    assert sorted(msgs) == ["/tf_wheels", "/wheel/odom"]
    _, m = msgs["/wheel/odom"][3]
    assert (m.header.frame_id, m.child_frame_id) == ("world", "robot")
    c = np.asarray(m.pose.covariance).reshape(6, 6)
    assert c[2, 2] == c[3, 3] == c[4, 4] == 1000.0
    tw = np.asarray(m.twist.covariance).reshape(6, 6)
    assert tw[1, 1] == tw[4, 4] == 1000.0
    ts = msgs["/tf_wheels"][3][1].transforms[0]
    assert (ts.header.frame_id, ts.child_frame_id) == ("world", "robot")
    out2 = tmp_path / "out2"
    res = odometry(capsys, bag, robot, out2, "--no-tf")
    assert res["tf"] == 0 and sorted(read_output(out2)) == ["/odom"]


# ------------------------------------------------------------------ real bags' quirks
def test_other_joints_on_the_topic_are_skipped(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, left, right = motion(40)
    msgs = []
    for k, m in enumerate(plain(stamps, left, right)):
        msgs.append(m)
        if k % 3 == 0:  # a gripper on the same topic, between the wheel messages
            msgs.append({"stamp": m["stamp"] + 5_000_000, "names": ["grip"], "position": [0.1]})
    bag = in_bag(tmp_path, fmt, "in", msgs)
    res = odometry(capsys, bag, robot, tmp_path / "out.bag")
    assert res["skipped"] == 14 and res["odometry"] == 40
    p = poses(read_output(tmp_path / "out.bag")["/odom"])
    np.testing.assert_allclose(p[:, :2], reference(left, right).poses[:, :2], atol=1e-12)
    code, out, err = run_cli(
        capsys,
        "ros-odometry",
        str(bag),
        "-o",
        str(tmp_path / "o2.bag"),
        "--robot",
        str(robot),
        "--left-joint",
        "wl",
        "--right-joint",
        "wr",
    )
    assert code == 0 and err == ""
    assert "wrote 40 nav_msgs/Odometry messages and 40 tf2_msgs/TFMessage" in out
    assert "skipped 14 JointState messages without both wheel joints" in out


def test_only_other_joints_is_an_error(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = write_bag(
        tmp_path / "in", [{"stamp": T0 + k, "names": ["grip"], "position": [0.0]} for k in range(5)]
    )
    code, out, err = run_cli(
        capsys,
        "ros-odometry",
        str(bag),
        "-o",
        str(tmp_path / "o"),
        "--robot",
        str(robot),
        "--left-joint",
        "wl",
        "--right-joint",
        "wr",
    )
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "has both joints 'wl' and 'wr'" in err and "(5 without)" in err


def test_velocity_only_joint_states_are_integrated(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, _, _ = motion(50)
    t = (stamps - stamps[0]) / NS
    wl, wr = 6.0 + np.sin(t), 6.5 + 0.5 * np.cos(3 * t)  # rad/s
    msgs = [{"stamp": int(s), "velocity": [a, b]} for s, a, b in zip(stamps, wl, wr, strict=True)]
    bag = in_bag(tmp_path, fmt, "vel", msgs)
    res = odometry(capsys, bag, robot, tmp_path / "out")
    assert res["source"] == "velocity"
    dt = np.diff(stamps) / NS
    left = np.concatenate(([0.0], np.cumsum(0.5 * (wl[1:] + wl[:-1]) * dt)))  # trapezoid
    right = np.concatenate(([0.0], np.cumsum(0.5 * (wr[1:] + wr[:-1]) * dt)))
    p = poses(read_output(tmp_path / "out")["/odom"])
    ref = reference(left, right)
    np.testing.assert_allclose(p[:, :2], ref.poses[:, :2], atol=1e-12)
    # and the trapezoid is close to the true angle: wheel angle = integral of velocity
    true_left = 6.0 * t + 1 - np.cos(t)
    np.testing.assert_allclose(left, true_left, atol=2e-4)
    code, out, _ = run_cli(
        capsys,
        "ros-odometry",
        str(bag),
        "-o",
        str(tmp_path / "o2"),
        "--robot",
        str(robot),
        "--left-joint",
        "wl",
        "--right-joint",
        "wr",
    )
    assert code == 0 and "velocities integrated over stamps" in out


def test_two_topics_need_topic(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, left, right = motion(30)
    msgs = plain(stamps, left, right)
    other = [dict(m, topic="/other/joint_states", position=[0.0, 0.0]) for m in msgs]
    bag = in_bag(tmp_path, fmt, "two", msgs + other)
    code, out, err = run_cli(
        capsys,
        "ros-odometry",
        str(bag),
        "-o",
        str(tmp_path / "o.bag"),
        "--robot",
        str(robot),
        "--left-joint",
        "wl",
        "--right-joint",
        "wr",
    )
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "on 2 topics (/joint_states, /other/joint_states)" in err and "--topic" in err
    res = odometry(capsys, bag, robot, tmp_path / "o.bag", "--topic", "/joint_states")
    assert res["topic"] == "/joint_states" and res["odometry"] == 30
    p = poses(read_output(tmp_path / "o.bag")["/odom"])
    np.testing.assert_allclose(p[:, :2], reference(left, right).poses[:, :2], atol=1e-12)
    code, _, err = run_cli(
        capsys,
        "ros-odometry",
        str(bag),
        "-o",
        str(tmp_path / "x.bag"),
        "--robot",
        str(robot),
        "--topic",
        "/nope",
    )
    assert code == 2 and "no sensor_msgs/JointState on `topic` '/nope'" in err


def test_wrapped_positions_are_unwrapped(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, left, right = motion(80)
    wrapped_l, wrapped_r = np.angle(np.exp(1j * left)), np.angle(np.exp(1j * right))
    assert np.all(np.abs(wrapped_l) <= np.pi) and np.ptp(left) > 20  # many turns
    bag = in_bag(tmp_path, fmt, "wrapped", plain(stamps, wrapped_l, wrapped_r))
    odometry(capsys, bag, robot, tmp_path / "out")
    p = poses(read_output(tmp_path / "out")["/odom"])
    ref = reference(left, right)
    np.testing.assert_allclose(p[:, :2], ref.poses[:, :2], atol=1e-11)
    log = read_joint_states(bag, "wl", "wr")
    np.testing.assert_allclose(log.left, left - left[0] + wrapped_l[0], atol=1e-12)


def test_out_of_order_messages_are_sorted(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, left, right = motion(40)
    msgs = plain(stamps, left, right)
    order = list(range(40))
    order[10], order[11] = 11, 10
    order[20:23] = [22, 20, 21]
    shuffled = [dict(msgs[i], log=stamps[0] + 1000 * j) for j, i in enumerate(order)]
    bag = in_bag(tmp_path, fmt, "shuffled", shuffled)
    res = odometry(capsys, bag, robot, tmp_path / "out.bag")
    assert res["reordered"] == 3
    odom = read_output(tmp_path / "out.bag")["/odom"]
    assert [rm.stamp_ns(m.header.stamp) for _, m in odom] == [int(s) for s in stamps]
    np.testing.assert_allclose(poses(odom)[:, :2], reference(left, right).poses[:, :2], atol=1e-12)


def test_duplicates(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, left, right = motion(20)
    msgs = plain(stamps, left, right)
    bag = in_bag(tmp_path, fmt, "dup", [*msgs[:5], msgs[4], *msgs[5:]])
    res = odometry(capsys, bag, robot, tmp_path / "out")
    assert res["duplicates"] == 1 and res["odometry"] == 20
    bad = in_bag(tmp_path, fmt, "bad", [*msgs[:5], dict(msgs[4], position=[0.0, 0.0])])
    with pytest.raises(OdokitInputError, match=f"same stamp {stamps[4]} ns"):
        read_joint_states(bad, "wl", "wr")


def test_output_safety(tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stamps, left, right = motion(10)
    bag = write_bag(tmp_path / "in", plain(stamps, left, right))
    precious = tmp_path / "precious"
    precious.mkdir()
    (precious / "thesis.tex").write_text("x")
    args = ["ros-odometry", str(bag), "--robot", str(robot), "--left-joint", "wl"]
    code, out, err = run_cli(capsys, *args, "--right-joint", "wr", "-o", str(precious), "--force")
    assert code == 2 and out == "" and "not an earlier odokit rosbag output" in err
    assert (precious / "thesis.tex").read_text() == "x"
    code, _, err = run_cli(
        capsys, *args, "--right-joint", "wr", "-o", str(tmp_path / "o.bag"), "--storage", "mcap"
    )
    assert code == 2 and "--storage mcap is for ROS 2" in err
    out_bag = tmp_path / "o"
    odometry(capsys, bag, robot, out_bag)
    odometry(capsys, bag, robot, out_bag, "--force")  # an earlier bag is replaced
    assert len(read_output(out_bag)["/odom"]) == 10


def test_write_odometry_validates(tmp_path: Path) -> None:
    ns = np.array([T0, T0 + 1], dtype=np.int64)
    poses, covs = np.zeros((2, 3)), np.zeros((2, 3, 3))
    with pytest.raises(OdokitInputError, match=r"`poses` to have shape \(N, 3\)"):
        write_odometry(tmp_path / "a", ns, np.zeros((2, 2)), covs)
    with pytest.raises(OdokitInputError, match=r"`t` to have shape \(2,\)"):
        write_odometry(tmp_path / "a", ns[:1], poses, covs)
    with pytest.raises(OdokitInputError, match="`storage`"):
        write_odometry(tmp_path / "a", ns, poses, covs, storage="zip")
    with pytest.raises(OdokitInputError, match="`unobserved_variance`"):
        write_odometry(tmp_path / "a", ns, poses, covs, unobserved_variance=float("nan"))
    assert not (tmp_path / "a").exists()

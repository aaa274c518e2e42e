"""The message functions of :mod:`odokit.io.ros_messages` that a ROS node uses, and the
documented node (docs/ros2_node.md) against the bag command, with a stand-in rclpy."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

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
    motion,
    odometry,
    plain,
    poses,
    read_output,
    run_cli,
    write_bag,
)

TF = "tf2_msgs/msg/TFMessage"


@pytest.fixture
def robot(tmp_path: Path) -> Path:
    return write_robot(tmp_path / "robot.toml", ROBOT, NOISE)


# ------------------------------------------------------------------ the node's functions
def _js(ns: int, names: list[str], pos: list[float], vel: list[float] = ()) -> Any:  # type: ignore[assignment]
    stamp = SimpleNamespace(sec=ns // NS, nanosec=ns % NS)
    return SimpleNamespace(
        header=SimpleNamespace(stamp=stamp), name=names, position=pos, velocity=list(vel)
    )


def test_wheel_reading_and_increment() -> None:
    assert rm.wheel_reading(_js(T0, ["grip"], [0.1]), "wl", "wr") is None
    assert rm.wheel_reading(_js(T0, ["wl", "wr"], [], []), "wl", "wr") is None
    r = rm.wheel_reading(_js(T0, ["wr", "x", "wl"], [1.0, 9.0, 2.0]), "wl", "wr")
    assert r == rm.WheelReading(T0, (2.0, 1.0), None)
    a = rm.WheelReading(T0, (3.0, -3.0), (1.0, 2.0))
    b = rm.WheelReading(T0 + NS // 10, (-3.0, 3.0), (3.0, 2.0))
    dl, dr, how = rm.joint_increment(a, b)
    assert how == "position"
    assert dl == pytest.approx(2 * np.pi - 6.0) and dr == pytest.approx(6.0 - 2 * np.pi)
    dl, dr, how = rm.joint_increment(rm.WheelReading(T0, None, (1.0, 2.0)), b)
    assert (how, dl, dr) == ("velocity", pytest.approx(0.2), pytest.approx(0.2))
    with pytest.raises(OdokitInputError, match="does not follow"):
        rm.joint_increment(b, a)
    with pytest.raises(OdokitInputError, match="neither positions"):
        rm.joint_increment(
            rm.WheelReading(T0, (0.0, 0.0), None), rm.WheelReading(T0 + 1, None, (1.0, 1.0))
        )
    inc = rm.JointStateIncrements("wl", "wr", 0.05, 0.05)
    assert inc.update(_js(T0, ["wl", "wr"], [0.0, 0.0])) is None  # the reference
    assert inc.update(_js(T0, ["wl", "wr"], [0.1, 0.1])) is None  # same stamp
    assert inc.update(_js(T0 + NS, ["wl", "wr"], [], [1.0, 1.0])) is None  # no common data
    assert inc.update(_js(T0 + 2 * NS, ["grip"], [1.0])) is None
    step = inc.update(_js(T0 + 3 * NS, ["wl", "wr"], [], [3.0, 1.0]))
    assert step == pytest.approx((2.0, 0.05 * 4.0, 0.05 * 2.0))  # trapezoid over 2 s
    assert (inc.skipped, inc.rejected) == (1, 2)
    with pytest.raises(OdokitInputError, match="`left_radius` > 0"):
        rm.JointStateIncrements("wl", "wr", 0.0, 0.05)


def test_time_message_exact() -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)
    for ns in (0, 1, NS - 1, T0, 2**62 + 7):
        assert rm.stamp_ns(rm.time_message(store.types, ns)) == ns


def test_message_classes_from_modules() -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)

    def fake_import(module: str) -> Any:  # nav_msgs.msg -> classes of that package
        pkg = module.replace(".", "/")
        return SimpleNamespace(
            **{k.rsplit("/", 1)[1]: v for k, v in store.types.items() if k.startswith(pkg + "/")}
        )

    classes = rm.message_classes(fake_import)
    assert set(classes) == set(rm.MESSAGE_TYPES)
    assert classes["nav_msgs/msg/Odometry"] is store.types["nav_msgs/msg/Odometry"]


def test_the_node_step_equals_the_bag_command(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The node's per-message step (JointStateOdometry, what odokit node runs), fed a bag's
    messages one at a time with rosbags' classes in place of ROS 2's (wrapped positions, a
    gripper on the topic), gives what ros-odometry writes (pose, covariances, twist,
    stamps, /tf); tests/io/test_ros2_live.py does the same through real rclpy."""
    from odokit.io.joint_odometry import JointStateOdometry
    from odokit.io.robot_file import read_robot

    stamps, left, right = motion(40)
    wl, wr = np.angle(np.exp(1j * left)), np.angle(np.exp(1j * right))
    msgs = plain(stamps, wl, wr)
    msgs.insert(7, {"stamp": int(stamps[6]) + 1, "names": ["grip"], "position": [0.0]})
    bag = write_bag(tmp_path / "in", msgs)
    odometry(capsys, bag, robot, tmp_path / "out")
    written = read_output(tmp_path / "out")
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF))
    rf = read_robot(robot)
    stream = JointStateOdometry(rf.robot, rf.noise, "wl", "wr")
    odom, tf = [], []
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            step = stream.update(reader.deserialize(raw, conn.msgtype))
            if step is not None:
                odom.append(stream.odometry_message(store.types, step))
                tf.append(stream.tf_message(store.types, step))
    assert stream.counts.skipped == 1
    assert len(odom) == len(tf) == 40  # every message, the first included
    for o, t, (_, wo), (_, wt) in zip(odom, tf, written["/odom"], written["/tf"], strict=True):
        # through the wire format, as a subscriber gets them
        o = store.deserialize_cdr(store.serialize_cdr(o, o.__msgtype__), o.__msgtype__)
        t = store.deserialize_cdr(store.serialize_cdr(t, t.__msgtype__), t.__msgtype__)
        th, wth = t.transforms[0].header, wt.transforms[0].header
        assert rm.stamp_ns(o.header.stamp) == rm.stamp_ns(wo.header.stamp)
        assert rm.stamp_ns(th.stamp) == rm.stamp_ns(wth.stamp) == rm.stamp_ns(o.header.stamp)
        assert o.header.frame_id == th.frame_id == "odom"
        assert o.child_frame_id == "base_link" and t.transforms[0].child_frame_id == "base_link"
        np.testing.assert_allclose(poses([(0, o)]), poses([(0, wo)]), atol=1e-12)
        np.testing.assert_allclose(poses([(0, t)]), poses([(0, wt)]), atol=1e-12)
        np.testing.assert_allclose(o.pose.covariance, wo.pose.covariance, rtol=1e-9, atol=1e-20)
        np.testing.assert_allclose(o.twist.covariance, wo.twist.covariance, rtol=1e-9, atol=1e-20)
        np.testing.assert_allclose(
            [o.twist.twist.linear.x, o.twist.twist.angular.z],
            [wo.twist.twist.linear.x, wo.twist.twist.angular.z],
            rtol=1e-9,
        )


def test_robot_without_noise_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bare = write_robot(tmp_path / "bare.toml", ROBOT)
    stamps, left, right = motion(10)
    bag = write_bag(tmp_path / "in", plain(stamps, left, right))
    args = ["ros-odometry", str(bag), "--robot", str(bare), "--left-joint", "wl"]
    code, out, err = run_cli(capsys, *args, "--right-joint", "wr", "-o", str(tmp_path / "o"))
    assert code == 2 and out == "" and err.count("\n") == 1 and "no [noise] table" in err
    assert not (tmp_path / "o").exists()
    res = odometry(capsys, bag, bare, tmp_path / "o", "--no-noise")
    assert res["odometry"] == 10
    c = np.asarray(read_output(tmp_path / "o")["/odom"][-1][1].pose.covariance).reshape(6, 6)
    assert np.all(c[np.ix_([0, 1, 5], [0, 1, 5])] == 0.0)


def test_read_joint_states_api(tmp_path: Path) -> None:
    stamps, left, right = motion(12)
    msgs = plain(stamps, left, right)
    msgs[3], msgs[4] = msgs[4], msgs[3]
    msgs.insert(2, {"stamp": int(stamps[1]), "names": ["caster"], "position": [1.0]})
    msgs = [dict(m, log=T0 + 1000 * k) for k, m in enumerate(msgs)]  # recorded in this order
    log = read_joint_states(write_bag(tmp_path / "b.bag", msgs), "wl", "wr")
    assert log.stamp_ns.dtype == np.int64 and log.stamp_ns.tolist() == stamps.tolist()
    assert (log.skipped, log.reordered, log.duplicates) == (1, 1, 0)
    assert (log.source, log.topic) == ("position", "/joint_states")
    np.testing.assert_allclose(log.left, left, atol=1e-12)
    np.testing.assert_allclose(log.t, stamps / 1e9, rtol=1e-15)
    zero = write_bag(tmp_path / "z", [dict(m, stamp=0, log=T0 + k) for k, m in enumerate(msgs)])
    with pytest.raises(OdokitInputError, match="every JointState header stamp is 0"):
        read_joint_states(zero, "wl", "wr")
    with pytest.raises(OdokitInputError, match="no such bag"):
        read_joint_states(tmp_path / "missing", "wl", "wr")
    ns = np.array([T0, T0 + 1], dtype=np.int64)
    with pytest.raises(OdokitInputError, match=r"`twists` to have shape \(2, 2\)"):
        write_odometry(
            tmp_path / "o", ns, np.zeros((2, 3)), np.zeros((2, 3, 3)), twists=np.zeros(2)
        )

"""``odokit node`` live on real rclpy (ROS 2 Kilted's wheels, the extra ``ros2``): the
bundled real run's JointStates published into the node in its own process give the
Odometry and /tf that ``odokit ros-odometry`` writes for the same bag, message for
message (pose and covariance to 1e-12, stamps exact); the node drops and counts what
ros-odometry drops, and resets by topic. DDS stays on loopback (tests/io/test_ros2_dds.py
checks the configuration; here the running node's sockets are looked at too)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from ros2_live import (
    DOMAIN_ID,
    dds_env,
    require_rclpy,
    sockets,
    spin_until,
    start_node,
    stop,
    tf2_msgs_missing,
)

WINDOW = 20  # messages in flight at most: far below every queue's depth (100)


@dataclass
class Run:
    """What one node run gave: the expected (bag) and the received messages."""

    expected_odom: list[Any]
    expected_tf: list[Any]
    odom: list[Any] = field(default_factory=list)
    tf: list[Any] = field(default_factory=list)
    no_tf: str | None = None  # why /tf could not be received
    extra: list[Any] = field(default_factory=list)  # Odometry after the bag (reset)
    socks: list[tuple[str, str, int]] = field(default_factory=list)
    status: int = -1
    log: str = ""


def _bag_messages(bag: Path, topic: str) -> list[Any]:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(conns)]


def _joint_state(src: Any) -> Any:
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp = Time(sec=int(src.header.stamp.sec), nanosec=int(src.header.stamp.nanosec))
    msg.name = list(src.name)
    msg.position = [float(v) for v in src.position]
    msg.velocity = [float(v) for v in src.velocity]
    return msg


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    """The example's bag through ros-odometry, and through the live node."""
    require_rclpy()
    from odokit.cli import main

    tmp = tmp_path_factory.mktemp("live")
    assert main(["example-data", str(tmp / "ex")]) == 0
    ex = tmp / "ex"
    out = tmp / "odom_bag"
    assert (
        main(
            [
                "ros-odometry",
                str(ex / "joint_states"),
                "-o",
                str(out),
                "--robot",
                str(ex / "robot.toml"),
            ]
        )
        == 0
    )
    res = Run(_bag_messages(out, "/odom"), _bag_messages(out, "/tf"))
    inputs = [_joint_state(m) for m in _bag_messages(ex / "joint_states", "/joint_states")]
    res.no_tf = tf2_msgs_missing()

    with dds_env(DOMAIN_ID) as env:
        import rclpy
        from geometry_msgs.msg import PoseWithCovarianceStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile
        from sensor_msgs.msg import JointState

        proc = start_node(
            env, "--robot", str(ex / "robot.toml"), "--ros-args", "-p", "report_period:=0.0"
        )
        context = rclpy.Context()
        rclpy.init(context=context)
        try:
            from rclpy.executors import SingleThreadedExecutor

            node = rclpy.create_node("odokit_test_driver", context=context)
            ex = SingleThreadedExecutor(context=context)
            ex.add_node(node)
            qos = QoSProfile(depth=100)
            pub = node.create_publisher(JointState, "joint_states", qos)
            reset = node.create_publisher(PoseWithCovarianceStamped, "reset_pose", 10)
            got: list[Any] = []
            node.create_subscription(Odometry, "odom", got.append, qos)
            tf_sub = None
            if res.no_tf is None:
                from tf2_msgs.msg import TFMessage

                tf_sub = node.create_subscription(TFMessage, "/tf", res.tf.append, 100)
            spin_until(
                ex,
                lambda: (
                    pub.get_subscription_count() > 0
                    and node.count_publishers("/odom") > 0
                    and reset.get_subscription_count() > 0
                    and (tf_sub is None or node.count_publishers("/tf") > 0)
                ),
                proc,
            )
            for k, msg in enumerate(inputs):
                spin_until(ex, lambda k=k: len(got) >= k - WINDOW, proc)
                pub.publish(msg)
            want_tf = len(res.expected_tf) if tf_sub is not None else 0
            spin_until(ex, lambda: len(got) >= len(inputs) and len(res.tf) >= want_tf, proc)
            res.odom = list(got)
            # what ros-odometry drops: a repeat, an earlier stamp, a message without the wheels
            last = inputs[-1]
            pub.publish(last)
            pub.publish(inputs[-3])
            gripper = _joint_state(last)
            gripper.name, gripper.position = ["gripper_joint"], [0.1]
            pub.publish(gripper)
            # a reset by topic, then one more message of no motion: the reset pose
            r = PoseWithCovarianceStamped()
            r.pose.pose.position.x, r.pose.pose.position.y = 1.5, -2.0
            r.pose.pose.orientation.z, r.pose.pose.orientation.w = math.sin(0.35), math.cos(0.35)
            cov = np.zeros((6, 6))
            cov[0, 0], cov[1, 1], cov[5, 5], cov[0, 1] = 0.04, 0.09, 0.01, 0.01
            cov[1, 0] = 0.01
            r.pose.covariance = cov.ravel().tolist()
            reset.publish(r)
            still = _joint_state(last)
            still.header.stamp.sec += 1
            n = len(got)
            _send_after_reset(ex, pub, still, got, n, proc)
            res.extra = got[n:]
            res.socks = sockets(proc.pid)
        finally:
            rclpy.shutdown(context=context)
            res.status, _, res.log = stop(proc)
    return res


def _send_after_reset(ex: Any, pub: Any, msg: Any, got: list[Any], n: int, proc: Any) -> None:
    """Publish ``msg`` once the reset has been taken (the node logs it); resend the
    no-motion message with later stamps until one comes out after the reset."""
    import time

    stamp = msg.header.stamp.sec
    while True:  # bounded by spin_until's hang guard
        msg.header.stamp.sec = stamp
        pub.publish(msg)
        spin_until(ex, lambda n=n: len(got) > n, proc)
        if abs(got[-1].pose.pose.position.x - 1.5) < 1e-9:
            return
        n = len(got)
        stamp += 1
        time.sleep(0.01)


def _pose_cov(m: Any) -> np.ndarray:
    p = m.pose.pose
    return np.array(
        [
            p.position.x,
            p.position.y,
            p.position.z,
            p.orientation.x,
            p.orientation.y,
            p.orientation.z,
            p.orientation.w,
            *m.pose.covariance,
        ]
    )


def _twist(m: Any) -> np.ndarray:
    t = m.twist.twist
    return np.array([t.linear.x, t.linear.y, t.angular.z, *m.twist.covariance])


def _stamp(m: Any) -> int:
    return int(m.header.stamp.sec) * 10**9 + int(m.header.stamp.nanosec)


def test_live_odometry_equals_ros_odometry(run: Run) -> None:
    """Every Odometry of the node equals ros-odometry's for the same JointState:
    stamps exact, pose and covariances to 1e-12."""
    assert run.status == 0, run.log[-2000:]
    assert len(run.odom) == len(run.expected_odom) == 1388
    for got, want in zip(run.odom, run.expected_odom, strict=True):
        assert _stamp(got) == _stamp(want)
        assert (got.header.frame_id, got.child_frame_id) == ("odom", "base_link")
        np.testing.assert_allclose(_pose_cov(got), _pose_cov(want), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(_twist(got), _twist(want), rtol=1e-12, atol=1e-12)
    # the covariance grows without bound: the last is far beyond the first steps'
    assert run.odom[-1].pose.covariance[0] > 100 * run.odom[10].pose.covariance[0]


def test_live_tf(run: Run) -> None:
    """odom -> base_link on /tf, one per Odometry, with its stamp and pose."""
    if run.no_tf is not None:
        pytest.skip(f"no tf2_msgs: {run.no_tf}")
    assert len(run.tf) >= len(run.expected_tf)
    for got, want in zip(run.tf, run.expected_tf, strict=False):
        (g,), (w,) = got.transforms, want.transforms
        assert _stamp(g) == _stamp(w)
        assert (g.header.frame_id, g.child_frame_id) == ("odom", "base_link")
        a, b = g.transform, w.transform
        np.testing.assert_allclose(
            [a.translation.x, a.translation.y, a.rotation.z, a.rotation.w],
            [b.translation.x, b.translation.y, b.rotation.z, b.rotation.w],
            rtol=1e-12,
            atol=1e-12,
        )


def test_live_counts_and_reset(run: Run) -> None:
    """The repeat, the earlier stamp and the gripper message are dropped and counted on
    the node's log line; the reset by topic sets pose and covariance."""
    line = [ln for ln in run.log.splitlines() if "odokit node:" in ln][-1]
    counts = dict(re.findall(r"(\w+) ([\d.]+)", line.split("odokit node:", 1)[1]))
    assert counts["duplicates"] == "1"
    assert counts["out_of_order"] == "1"
    assert counts["skipped"] == "1"
    assert counts["rejected"] == "0"
    assert int(counts["resets"]) == 1
    m = run.extra[-1]
    c = np.array(m.pose.covariance).reshape(6, 6)
    assert m.pose.pose.position.x == pytest.approx(1.5, abs=1e-12)
    assert m.pose.pose.position.y == pytest.approx(-2.0, abs=1e-12)
    assert 2 * math.atan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w) == pytest.approx(
        0.7
    )
    np.testing.assert_allclose(
        c[np.ix_([0, 1, 5], [0, 1, 5])],
        [[0.04, 0.01, 0], [0.01, 0.09, 0], [0, 0, 0.01]],
        atol=1e-15,
    )


def test_live_node_sockets_on_loopback(run: Run) -> None:
    """The running node's sockets that listen on this domain's RTPS ports are on
    127.0.0.1; none listens on the multicast discovery port (7400 + 250 * domain)."""
    base = 7400 + 250 * DOMAIN_ID
    rtps = [s for s in run.socks if base <= s[2] < base + 250]
    assert rtps, run.socks
    assert all(addr == "127.0.0.1" for _, addr, _ in rtps), rtps
    assert base not in {port for _, _, port in run.socks}

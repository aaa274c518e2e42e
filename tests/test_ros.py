"""ROS bags as real robots record them, written here with rosbags itself (not odokit's
writer): stamps to the nanosecond, other joints on the topic, velocity-only JointState,
several topics, wrapped positions, messages out of order, /tf; and the message functions
of :mod:`odokit.io.ros_messages` that a ROS node uses."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from odokit.cli import main
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.error_model import WheelNoise
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError
from odokit.io import ros_messages as rm
from odokit.io.robot_file import write_robot
from odokit.io.rosbag import read_joint_states, write_odometry

NS = 1_000_000_000
ROBOT = DiffDrive(0.3, 0.1, 0.102, 1000)
NOISE = WheelNoise(2e-3, 3e-3)
JS = "sensor_msgs/msg/JointState"
T0 = 1_700_000_000 * NS + 123_456_789  # an epoch stamp: float seconds lose ~100 ns here


@pytest.fixture
def robot(tmp_path: Path) -> Path:
    return write_robot(tmp_path / "robot.toml", ROBOT, NOISE)


def _motion(n: int = 60, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Header stamps (ns, odd values, uneven intervals) and unwrapped wheel angles."""
    rng = np.random.default_rng(seed)
    stamps = T0 + np.cumsum(rng.integers(19_000_001, 21_000_003, n)).astype(np.int64)
    left = 2.0 + np.cumsum(0.3 + 0.05 * rng.standard_normal(n))
    right = 1.0 + np.cumsum(0.34 + 0.05 * rng.standard_normal(n))
    return stamps, left, right


def _msg(
    store: Any, ns: int, names: list[str], pos: list[float], vel: list[float], seq: int
) -> Any:
    T = store.types
    sec, nsec = divmod(int(ns), NS)
    kw = {"seq": seq} if "seq" in T["std_msgs/msg/Header"].__dataclass_fields__ else {}
    return T[JS](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec), frame_id="", **kw
        ),
        name=names,
        position=np.array(pos, dtype=float),
        velocity=np.array(vel, dtype=float),
        effort=np.zeros(0),
    )


def write_bag(path: Path, messages: list[dict[str, Any]], storage: str = "sqlite3") -> Path:
    """A JointState bag written with rosbags: each message a dict with ``stamp`` (header,
    ns), optional ``log`` (log time, ns; default stamp + 37 us), ``topic``, ``names``,
    ``position``, ``velocity``; written in the order given."""
    ros1 = path.suffix == ".bag"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if ros1:
        writer: Any = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    with writer:
        conns: dict[str, Any] = {}
        for k, m in enumerate(messages):
            topic = m.get("topic", "/joint_states")
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, JS, typestore=store)
            msg = _msg(
                store,
                m["stamp"],
                m.get("names", ["wl", "wr"]),
                m.get("position", []),
                m.get("velocity", []),
                k,
            )
            writer.write(conns[topic], int(m.get("log", m["stamp"] + 37_001)), ser(msg, JS))
    return path


@pytest.fixture(params=["ros1", "sqlite3", "mcap"])
def fmt(request: pytest.FixtureRequest) -> str:
    """The input bag's format: ROS 1, ROS 2 sqlite3, ROS 2 mcap."""
    kind: str = request.param
    return kind


def in_bag(tmp_path: Path, fmt: str, stem: str, messages: list[dict[str, Any]]) -> Path:
    """:func:`write_bag` in the format ``fmt``."""
    path = tmp_path / (f"{stem}.bag" if fmt == "ros1" else stem)
    return write_bag(path, messages, "mcap" if fmt == "mcap" else "sqlite3")


def _plain(stamps: np.ndarray, left: np.ndarray, right: np.ndarray) -> list[dict[str, Any]]:
    return [
        {"stamp": int(s), "position": [a, b]} for s, a, b in zip(stamps, left, right, strict=True)
    ]


def read_output(path: Path) -> dict[str, list[Any]]:
    """Every message of an output bag, by topic, as (log time, message)."""
    out: dict[str, list[Any]] = {}
    with AnyReader([path]) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    return out


def _poses(msgs: list[Any]) -> np.ndarray:
    p = []
    for _, m in msgs:
        pose = m.pose.pose if hasattr(m, "pose") else None
        if pose is None:
            tr = m.transforms[0].transform
            pos, q = tr.translation, tr.rotation
        else:
            pos, q = pose.position, pose.orientation
        p.append([pos.x, pos.y, 2 * np.arctan2(q.z, q.w)])
    return np.array(p)


def _reference(left: np.ndarray, right: np.ndarray) -> Any:
    return dead_reckon(np.diff(left) * 0.05, np.diff(right) * 0.051, 0.3, 2e-3, 3e-3)


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def _odometry(
    capsys: pytest.CaptureFixture[str], bag: Path, robot: Path, out: Path, *extra: str
) -> dict[str, Any]:
    code, stdout, err = _run(
        capsys,
        "ros-odometry",
        str(bag),
        "-o",
        str(out),
        "--robot",
        str(robot),
        "--left-joint",
        "wl",
        "--right-joint",
        "wr",
        "--json",
        *extra,
    )
    assert code == 0, err
    assert err == ""
    res: dict[str, Any] = json.loads(stdout)
    return res


def _same_angle(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(np.exp(1j * a), np.exp(1j * b), atol=1e-12)


# ------------------------------------------------------------------ stamps and /tf
@pytest.mark.parametrize("kind", ["ros1.bag", "sqlite3", "mcap"])
def test_stamps_exact_and_tf(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], kind: str
) -> None:
    stamps, left, right = _motion()
    storage = "mcap" if kind == "mcap" else "sqlite3"
    bag = write_bag(tmp_path / f"in_{kind}", _plain(stamps, left, right), storage)
    out = tmp_path / ("out.bag" if kind.endswith(".bag") else "out")
    extra = [] if kind.endswith(".bag") else ["--storage", storage]
    res = _odometry(capsys, bag, robot, out, *extra)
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
    ref = _reference(left, right)
    p_odom, p_tf = _poses(odom), _poses(tf)
    np.testing.assert_array_equal(p_tf, p_odom)  # the same pose, bit for bit
    np.testing.assert_allclose(p_odom[:, :2], ref.poses[:, :2], atol=1e-12)
    _same_angle(p_odom[:, 2], ref.poses[:, 2])
    c = np.array([np.asarray(m.pose.covariance).reshape(6, 6) for _, m in odom])
    np.testing.assert_allclose(c[:, [0, 1, 5]][:, :, [0, 1, 5]], ref.covs, rtol=1e-12, atol=1e-20)
    if kind.endswith(".bag"):  # ROS 1: seq filled
        assert [m.header.seq for _, m in odom] == list(range(stamps.size))
        assert [m.transforms[0].header.seq for _, m in tf] == list(range(stamps.size))
    else:
        meta = (out / "metadata.yaml").read_text()
        assert f"storage_identifier: {storage}" in meta


def test_output_options(tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stamps, left, right = _motion(20)
    bag = write_bag(tmp_path / "in", _plain(stamps, left, right))
    out = tmp_path / "out"
    _odometry(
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
    res = _odometry(capsys, bag, robot, out2, "--no-tf")
    assert res["tf"] == 0 and sorted(read_output(out2)) == ["/odom"]


# ------------------------------------------------------------------ real bags' quirks
def test_other_joints_on_the_topic_are_skipped(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, left, right = _motion(40)
    msgs = []
    for k, m in enumerate(_plain(stamps, left, right)):
        msgs.append(m)
        if k % 3 == 0:  # a gripper on the same topic, between the wheel messages
            msgs.append({"stamp": m["stamp"] + 5_000_000, "names": ["grip"], "position": [0.1]})
    bag = in_bag(tmp_path, fmt, "in", msgs)
    res = _odometry(capsys, bag, robot, tmp_path / "out.bag")
    assert res["skipped"] == 14 and res["odometry"] == 40
    p = _poses(read_output(tmp_path / "out.bag")["/odom"])
    np.testing.assert_allclose(p[:, :2], _reference(left, right).poses[:, :2], atol=1e-12)
    code, out, err = _run(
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
    code, out, err = _run(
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
    stamps, _, _ = _motion(50)
    t = (stamps - stamps[0]) / NS
    wl, wr = 6.0 + np.sin(t), 6.5 + 0.5 * np.cos(3 * t)  # rad/s
    msgs = [{"stamp": int(s), "velocity": [a, b]} for s, a, b in zip(stamps, wl, wr, strict=True)]
    bag = in_bag(tmp_path, fmt, "vel", msgs)
    res = _odometry(capsys, bag, robot, tmp_path / "out")
    assert res["source"] == "velocity"
    dt = np.diff(stamps) / NS
    left = np.concatenate(([0.0], np.cumsum(0.5 * (wl[1:] + wl[:-1]) * dt)))  # trapezoid
    right = np.concatenate(([0.0], np.cumsum(0.5 * (wr[1:] + wr[:-1]) * dt)))
    p = _poses(read_output(tmp_path / "out")["/odom"])
    ref = _reference(left, right)
    np.testing.assert_allclose(p[:, :2], ref.poses[:, :2], atol=1e-12)
    # and the trapezoid is close to the true angle: wheel angle = integral of velocity
    true_left = 6.0 * t + 1 - np.cos(t)
    np.testing.assert_allclose(left, true_left, atol=2e-4)
    code, out, _ = _run(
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
    stamps, left, right = _motion(30)
    msgs = _plain(stamps, left, right)
    other = [dict(m, topic="/other/joint_states", position=[0.0, 0.0]) for m in msgs]
    bag = in_bag(tmp_path, fmt, "two", msgs + other)
    code, out, err = _run(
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
    res = _odometry(capsys, bag, robot, tmp_path / "o.bag", "--topic", "/joint_states")
    assert res["topic"] == "/joint_states" and res["odometry"] == 30
    p = _poses(read_output(tmp_path / "o.bag")["/odom"])
    np.testing.assert_allclose(p[:, :2], _reference(left, right).poses[:, :2], atol=1e-12)
    code, _, err = _run(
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
    stamps, left, right = _motion(80)
    wrapped_l, wrapped_r = np.angle(np.exp(1j * left)), np.angle(np.exp(1j * right))
    assert np.all(np.abs(wrapped_l) <= np.pi) and np.ptp(left) > 20  # many turns
    bag = in_bag(tmp_path, fmt, "wrapped", _plain(stamps, wrapped_l, wrapped_r))
    _odometry(capsys, bag, robot, tmp_path / "out")
    p = _poses(read_output(tmp_path / "out")["/odom"])
    ref = _reference(left, right)
    np.testing.assert_allclose(p[:, :2], ref.poses[:, :2], atol=1e-11)
    log = read_joint_states(bag, "wl", "wr")
    np.testing.assert_allclose(log.left, left - left[0] + wrapped_l[0], atol=1e-12)


def test_out_of_order_messages_are_sorted(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, left, right = _motion(40)
    msgs = _plain(stamps, left, right)
    order = list(range(40))
    order[10], order[11] = 11, 10
    order[20:23] = [22, 20, 21]
    shuffled = [dict(msgs[i], log=stamps[0] + 1000 * j) for j, i in enumerate(order)]
    bag = in_bag(tmp_path, fmt, "shuffled", shuffled)
    res = _odometry(capsys, bag, robot, tmp_path / "out.bag")
    assert res["reordered"] == 3
    odom = read_output(tmp_path / "out.bag")["/odom"]
    assert [rm.stamp_ns(m.header.stamp) for _, m in odom] == [int(s) for s in stamps]
    np.testing.assert_allclose(
        _poses(odom)[:, :2], _reference(left, right).poses[:, :2], atol=1e-12
    )


def test_duplicates(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], fmt: str
) -> None:
    stamps, left, right = _motion(20)
    msgs = _plain(stamps, left, right)
    bag = in_bag(tmp_path, fmt, "dup", [*msgs[:5], msgs[4], *msgs[5:]])
    res = _odometry(capsys, bag, robot, tmp_path / "out")
    assert res["duplicates"] == 1 and res["odometry"] == 20
    bad = in_bag(tmp_path, fmt, "bad", [*msgs[:5], dict(msgs[4], position=[0.0, 0.0])])
    with pytest.raises(OdokitInputError, match=f"same stamp {stamps[4]} ns"):
        read_joint_states(bad, "wl", "wr")


def test_output_safety(tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stamps, left, right = _motion(10)
    bag = write_bag(tmp_path / "in", _plain(stamps, left, right))
    precious = tmp_path / "precious"
    precious.mkdir()
    (precious / "thesis.tex").write_text("x")
    args = ["ros-odometry", str(bag), "--robot", str(robot), "--left-joint", "wl"]
    code, out, err = _run(capsys, *args, "--right-joint", "wr", "-o", str(precious), "--force")
    assert code == 2 and out == "" and "not an earlier odokit rosbag output" in err
    assert (precious / "thesis.tex").read_text() == "x"
    code, _, err = _run(
        capsys, *args, "--right-joint", "wr", "-o", str(tmp_path / "o.bag"), "--storage", "mcap"
    )
    assert code == 2 and "--storage mcap is for ROS 2" in err
    out_bag = tmp_path / "o"
    _odometry(capsys, bag, robot, out_bag)
    _odometry(capsys, bag, robot, out_bag, "--force")  # an earlier bag is replaced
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


def _node_code() -> str:
    text = (Path(__file__).resolve().parents[1] / "docs" / "ros2_node.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert len(code.splitlines()) < 60  # glue only
    return code


class _FakeNode:
    """What the node uses of rclpy.node.Node: parameters, publishers, a subscription."""

    params: ClassVar[dict[str, Any]] = {}

    def __init__(self, name: str) -> None:
        self.published: dict[str, list[Any]] = {}
        self.callbacks: dict[str, Any] = {}

    def declare_parameter(self, name: str, default: Any) -> Any:
        return SimpleNamespace(value=self.params.get(name, default))

    def create_publisher(self, cls: Any, topic: str, qos: int) -> Any:
        out = self.published.setdefault(topic, [])
        return SimpleNamespace(publish=out.append)

    def create_subscription(self, cls: Any, topic: str, callback: Any, qos: int) -> None:
        self.callbacks[topic] = callback


def _fake_ros(monkeypatch: pytest.MonkeyPatch, store: Any) -> None:
    """rclpy and the ROS 2 message packages, with rosbags' message classes."""
    import sys

    packages: dict[str, dict[str, Any]] = {}
    for name, cls in store.types.items():
        pkg, sub, short = name.split("/")
        packages.setdefault(f"{pkg}.{sub}", {})[short] = cls
    for module, classes in packages.items():
        monkeypatch.setitem(sys.modules, module, SimpleNamespace(**classes))
    monkeypatch.setitem(sys.modules, "rclpy", SimpleNamespace(init=None, spin=None))
    monkeypatch.setitem(sys.modules, "rclpy.node", SimpleNamespace(Node=_FakeNode))


def test_the_documented_node_equals_the_bag_command(
    tmp_path: Path, robot: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """docs/ros2_node.md's node, run on a bag's messages with rosbags' classes in place of
    ROS 2's, publishes what ros-odometry writes (pose, covariances, twist, stamps, /tf)."""
    stamps, left, right = _motion(40)
    wl, wr = np.angle(np.exp(1j * left)), np.angle(np.exp(1j * right))
    msgs = _plain(stamps, wl, wr)
    msgs.insert(7, {"stamp": int(stamps[6]) + 1, "names": ["grip"], "position": [0.0]})
    bag = write_bag(tmp_path / "in", msgs)
    _odometry(capsys, bag, robot, tmp_path / "out")
    written = read_output(tmp_path / "out")
    store = get_typestore(Stores.ROS2_HUMBLE)
    _fake_ros(monkeypatch, store)
    monkeypatch.setattr(
        _FakeNode, "params", {"robot_file": str(robot), "left_joint": "wl", "right_joint": "wr"}
    )
    namespace: dict[str, Any] = {"__name__": "odokit_odometry"}
    exec(compile(_node_code(), "docs/ros2_node.md", "exec"), namespace)
    node = namespace["OdokitOdometry"]()
    with AnyReader([bag]) as reader:
        for conn, _, raw in reader.messages():
            node.callbacks["joint_states"](reader.deserialize(raw, conn.msgtype))
    assert node.increments.skipped == 1
    odom, tf = node.published["odom"], node.published["/tf"]
    assert len(odom) == len(tf) == 39  # every message after the first
    for o, t, (_, wo), (_, wt) in zip(
        odom, tf, written["/odom"][1:], written["/tf"][1:], strict=True
    ):
        # through the wire format, as a subscriber gets them
        o = store.deserialize_cdr(store.serialize_cdr(o, o.__msgtype__), o.__msgtype__)
        t = store.deserialize_cdr(store.serialize_cdr(t, t.__msgtype__), t.__msgtype__)
        th, wth = t.transforms[0].header, wt.transforms[0].header
        assert rm.stamp_ns(o.header.stamp) == rm.stamp_ns(wo.header.stamp)
        assert rm.stamp_ns(th.stamp) == rm.stamp_ns(wth.stamp) == rm.stamp_ns(o.header.stamp)
        assert o.header.frame_id == th.frame_id == "odom"
        assert o.child_frame_id == "base_link" and t.transforms[0].child_frame_id == "base_link"
        np.testing.assert_allclose(_poses([(0, o)]), _poses([(0, wo)]), atol=1e-12)
        np.testing.assert_allclose(_poses([(0, t)]), _poses([(0, wt)]), atol=1e-12)
        np.testing.assert_allclose(o.pose.covariance, wo.pose.covariance, rtol=1e-9, atol=1e-20)
        np.testing.assert_allclose(o.twist.covariance, wo.twist.covariance, rtol=1e-9, atol=1e-20)
        np.testing.assert_allclose(
            [o.twist.twist.linear.x, o.twist.twist.angular.z],
            [wo.twist.twist.linear.x, wo.twist.twist.angular.z],
            rtol=1e-9,
        )


def test_robot_without_noise_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bare = write_robot(tmp_path / "bare.toml", ROBOT)
    stamps, left, right = _motion(10)
    bag = write_bag(tmp_path / "in", _plain(stamps, left, right))
    args = ["ros-odometry", str(bag), "--robot", str(bare), "--left-joint", "wl"]
    code, out, err = _run(capsys, *args, "--right-joint", "wr", "-o", str(tmp_path / "o"))
    assert code == 2 and out == "" and err.count("\n") == 1 and "no [noise] table" in err
    assert not (tmp_path / "o").exists()
    res = _odometry(capsys, bag, bare, tmp_path / "o", "--no-noise")
    assert res["odometry"] == 10
    c = np.asarray(read_output(tmp_path / "o")["/odom"][-1][1].pose.covariance).reshape(6, 6)
    assert np.all(c[np.ix_([0, 1, 5], [0, 1, 5])] == 0.0)


def test_read_joint_states_api(tmp_path: Path) -> None:
    stamps, left, right = _motion(12)
    msgs = _plain(stamps, left, right)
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

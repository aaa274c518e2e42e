"""ROS bags as real robots record them, written with rosbags itself (not odokit's writer),
and what the tests of ``ros-odometry`` and of the ROS node share: the JointState stream of a
moving robot, the bag writer, the output reader and the reference dead reckoning."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from odokit.cli import main
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.error_model import WheelNoise
from odokit.core.robot import DiffDrive

NS = 1_000_000_000
ROBOT = DiffDrive(0.3, 0.1, 0.102, 1000)
NOISE = WheelNoise(2e-3, 3e-3)
JS = "sensor_msgs/msg/JointState"
T0 = 1_700_000_000 * NS + 123_456_789  # an epoch stamp: float seconds lose ~100 ns here


def motion(n: int = 60, seed: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Header stamps (ns, odd values, uneven intervals) and unwrapped wheel angles."""
    rng = np.random.default_rng(seed)
    stamps = T0 + np.cumsum(rng.integers(19_000_001, 21_000_003, n)).astype(np.int64)
    left = 2.0 + np.cumsum(0.3 + 0.05 * rng.standard_normal(n))
    right = 1.0 + np.cumsum(0.34 + 0.05 * rng.standard_normal(n))
    return stamps, left, right


def joint_state(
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
            msg = joint_state(
                store,
                m["stamp"],
                m.get("names", ["wl", "wr"]),
                m.get("position", []),
                m.get("velocity", []),
                k,
            )
            writer.write(conns[topic], int(m.get("log", m["stamp"] + 37_001)), ser(msg, JS))
    return path


def in_bag(tmp_path: Path, fmt: str, stem: str, messages: list[dict[str, Any]]) -> Path:
    """:func:`write_bag` in the format ``fmt``."""
    path = tmp_path / (f"{stem}.bag" if fmt == "ros1" else stem)
    return write_bag(path, messages, "mcap" if fmt == "mcap" else "sqlite3")


def plain(stamps: np.ndarray, left: np.ndarray, right: np.ndarray) -> list[dict[str, Any]]:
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


def poses(msgs: list[Any]) -> np.ndarray:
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


def reference(left: np.ndarray, right: np.ndarray) -> Any:
    return dead_reckon(np.diff(left) * 0.05, np.diff(right) * 0.051, 0.3, 2e-3, 3e-3)


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def odometry(
    capsys: pytest.CaptureFixture[str], bag: Path, robot: Path, out: Path, *extra: str
) -> dict[str, Any]:
    code, stdout, err = run_cli(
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


def same_angle(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(np.exp(1j * a), np.exp(1j * b), atol=1e-12)

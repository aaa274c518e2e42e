"""ROS 1 and ROS 2 bags through the ``rosbags`` package (optional extra ``ros``).

In (:func:`read_joint_states`): the ``sensor_msgs/JointState`` messages of one topic (a
bag with JointState on several topics needs ``topic``; the error lists them). Each
message's two wheel joints become wheel angles as :mod:`odokit.io.ros_messages` says:

- a message without both wheel joints (a gripper or a caster on the same topic) is
  skipped and counted (``JointLog.skipped``);
- positions wrapped to ``(-pi, pi]`` (continuous joints) are unwrapped;
- velocity-only messages (``position`` empty: ros2_control with
  ``position_feedback: false``) are integrated over the stamps by the trapezoidal rule
  (``JointLog.source`` says which was used);
- messages out of stamp order are sorted by stamp and counted (``JointLog.reordered``);
  a message repeated with the same stamp and values is dropped (``JointLog.duplicates``),
  two different messages with the same stamp are refused.

Stamps are the header stamps as integer nanoseconds (``JointLog.stamp_ns``), never float
seconds, so the output carries the input's stamps to the nanosecond.

Out (:func:`write_odometry`): ``nav_msgs/Odometry`` whose ``pose.covariance`` (6 x 6,
row-major over x, y, z, roll, pitch, yaw) carries the propagated covariance: x, y, yaw
and their correlations from odokit, the unobserved z, roll, pitch set to
``unobserved_variance`` (1e6 by default, as drivers' configurations do), and the twist
over each interval with its covariance (:class:`odokit.core.online.OdometryEstimator`'s
model); and ``tf2_msgs/TFMessage`` on ``/tf``, one ``odom -> base_link`` transform per
Odometry message with the same stamp and pose. Header stamp = the input's header stamp,
bag log time = header stamp; ROS 1 headers get ``seq`` 0, 1, 2, ... A path ending in
``.bag`` is written as ROS 1, anything else as a ROS 2 bag folder (``storage`` sqlite3 or
mcap). The bag is written beside the target and renamed into place when complete.
"""

from __future__ import annotations

import contextlib
import os
import sqlite3
import stat
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from odokit.core.checks import FloatArray
from odokit.errors import OdokitInputError, OutputError
from odokit.io.outputs import atomic_dir, check_output
from odokit.io.ros_messages import (
    NS,
    WheelReading,
    check_topic,
    joint_increment,
    odometry_message,
    tf_message,
    wheel_reading,
)

__all__ = [
    "BAG_VERSIONS",
    "HUMBLE_BAG_VERSION",
    "JointLog",
    "WheelReadings",
    "read_joint_states",
    "read_wheel_readings",
    "write_joint_states",
    "write_odometry",
]

JOINT_STATE = ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
STORAGES = ("sqlite3", "mcap")
# rosbag2 metadata versions written. Humble's reader (rosbag2_storage metadata_io.cpp,
# branch humble; its own version is 5) takes ``offered_qos_profiles`` as a string, which
# versions up to 8 write; version 9 (Jazzy on) writes it as a YAML list, and Humble fails
# ("Exception on parsing info file: ... bad conversion"). rosbags writes 8 or 9.
HUMBLE_BAG_VERSION = 8
BAG_VERSIONS = (8, 9)
_TF_ROS1 = "geometry_msgs/TransformStamped[] transforms"


def _rosbags() -> Any:
    try:
        import rosbags
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise OdokitInputError("ROS bags need rosbags: pip install 'odokit[ros]'") from exc
    import rosbags.highlevel
    import rosbags.rosbag1
    import rosbags.rosbag2
    import rosbags.typesys

    return rosbags


@dataclass(frozen=True)
class JointLog:
    """Wheel joint angles at the JointState stamps.

    ``t`` (s, float) and ``stamp_ns`` (int64 ns, exact; from ``t`` if not given);
    ``left``, ``right`` (rad, unwrapped). The reader's notes: ``skipped`` messages without
    the wheel joints, ``reordered`` messages sorted back into stamp order, ``duplicates``
    dropped, ``source`` ``"position"``, ``"velocity"`` or ``"position+velocity"``, and the
    ``topic`` read.
    """

    t: FloatArray
    left: FloatArray
    right: FloatArray
    stamp_ns: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    skipped: int = 0
    reordered: int = 0
    duplicates: int = 0
    source: str = "position"
    topic: str = ""

    def __post_init__(self) -> None:
        if self.stamp_ns.size == 0 and np.size(self.t):
            ns = np.array([round(float(s) * NS) for s in np.asarray(self.t)], dtype=np.int64)
            object.__setattr__(self, "stamp_ns", ns)


def _joint_connections(reader: Any, p: Path, topic: str | None) -> list[Any]:
    conns = [c for c in reader.connections if c.msgtype in JOINT_STATE]
    topics = sorted({c.topic for c in conns})
    if not topics:
        raise OdokitInputError(f"{p}: no sensor_msgs/JointState messages")
    if topic is None and len(topics) > 1:
        raise OdokitInputError(
            f"{p}: sensor_msgs/JointState on {len(topics)} topics ({', '.join(topics)}); "
            "choose one with `topic` (--topic)"
        )
    if topic is not None and topic not in topics:
        raise OdokitInputError(
            f"{p}: no sensor_msgs/JointState on `topic` {topic!r} (JointState topics: "
            f"{', '.join(topics)})"
        )
    return [c for c in conns if c.topic == (topic or topics[0])]


def _read_readings(
    p: Path, left_joint: str, right_joint: str, topic: str | None
) -> tuple[list[WheelReading], int, str]:
    rb = _rosbags()
    out: list[WheelReading] = []
    skipped = 0
    try:
        with rb.highlevel.AnyReader([p]) as reader:
            conns = _joint_connections(reader, p, topic)
            for conn, _, raw in reader.messages(connections=conns):
                r = wheel_reading(reader.deserialize(raw, conn.msgtype), left_joint, right_joint)
                if r is None:
                    skipped += 1
                else:
                    out.append(r)
    except OdokitInputError:
        raise
    except Exception as exc:
        raise OdokitInputError(f"{p}: cannot read the bag: {exc}") from exc
    if not out:
        raise OdokitInputError(
            f"{p}: no JointState message on {conns[0].topic} has both joints "
            f"{left_joint!r} and {right_joint!r} with a position or a velocity "
            f"({skipped} without)"
        )
    return out, skipped, conns[0].topic


def _in_order(p: Path, readings: list[WheelReading]) -> tuple[list[WheelReading], int, int]:
    """Sorted by stamp (stable); the number out of order; repeated messages dropped."""
    stamps = np.array([r.stamp_ns for r in readings], dtype=np.int64)
    if stamps.size > 1 and not np.any(stamps):
        raise OdokitInputError(
            f"{p}: every JointState header stamp is 0 (not set by the driver); odokit "
            "stamps its output with the header stamps and cannot order these messages"
        )
    running = np.maximum.accumulate(stamps)
    reordered = int(np.count_nonzero(stamps[1:] < running[:-1]))
    ordered = [readings[i] for i in np.argsort(stamps, kind="stable")]
    out = ordered[:1]
    for r in ordered[1:]:
        if r.stamp_ns == out[-1].stamp_ns:
            if r != out[-1]:
                raise OdokitInputError(
                    f"{p}: two different JointState messages with the same stamp {r.stamp_ns} ns"
                )
            continue
        out.append(r)
    return out, reordered, len(ordered) - len(out)


@dataclass(frozen=True)
class WheelReadings:
    """The wheel readings of a bag's JointState messages in stamp order, repeated
    messages dropped, and the reader's notes (as :class:`JointLog`'s)."""

    readings: list[WheelReading]
    skipped: int
    reordered: int
    duplicates: int
    topic: str


def read_wheel_readings(
    path: str | Path, left_joint: str, right_joint: str, topic: str | None = None
) -> WheelReadings:
    """The wheel joints' readings of the JointState messages of a ROS 1 or ROS 2 bag,
    sorted by stamp (module docstring), one per message, for
    :class:`odokit.io.joint_odometry.JointStateOdometry`."""
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except OSError:
        raise OdokitInputError(f"{p}: no such bag") from None
    if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
        raise OdokitInputError(f"{p}: not a bag (neither a regular file nor a folder)")
    readings, skipped, used = _read_readings(p, left_joint, right_joint, topic)
    readings, reordered, dups = _in_order(p, readings)
    return WheelReadings(readings, skipped, reordered, dups, used)


def read_joint_states(
    path: str | Path, left_joint: str, right_joint: str, topic: str | None = None
) -> JointLog:
    """The wheel joints of the JointState messages of a ROS 1 or ROS 2 bag (module
    docstring: skipped messages, unwrapping, velocity-only messages, stamp order)."""
    p = Path(path)
    w = read_wheel_readings(p, left_joint, right_joint, topic)
    readings, skipped, reordered, dups, used = (
        w.readings,
        w.skipped,
        w.reordered,
        w.duplicates,
        w.topic,
    )
    if len(readings) < 2:
        raise OdokitInputError(
            f"{p}: fewer than 2 JointState messages with the wheel joints on {used}"
        )
    first = readings[0].position or (0.0, 0.0)
    inc = np.empty((len(readings), 2))
    inc[0] = first
    sources = set()
    for k in range(1, len(readings)):
        try:
            dl, dr, how = joint_increment(readings[k - 1], readings[k])
        except OdokitInputError as exc:
            raise OdokitInputError(f"{p}: {exc}") from None
        inc[k] = dl, dr
        sources.add(how)
    angles = np.cumsum(inc, axis=0)
    ns = np.array([r.stamp_ns for r in readings], dtype=np.int64)
    source = "+".join(s for s in ("position", "velocity") if s in sources)
    t = ns / NS  # float seconds, for arithmetic; ``ns`` is exact
    return JointLog(t, angles[:, 0], angles[:, 1], ns, skipped, reordered, dups, source, used)


# ---------------------------------------------------------------------------- writing
def _typestore(ros1: bool) -> Any:
    rb = _rosbags()
    ts = rb.typesys
    store = ts.get_typestore(ts.Stores.ROS1_NOETIC if ros1 else ts.Stores.ROS2_HUMBLE)
    if "tf2_msgs/msg/TFMessage" not in store.types:
        store.register(ts.get_types_from_msg(_TF_ROS1, "tf2_msgs/msg/TFMessage"))
    return store


def _writer(path: Path, ros1: bool, storage: str, version: int = HUMBLE_BAG_VERSION) -> Any:
    rb = _rosbags()
    if ros1:
        return rb.rosbag1.Writer(path)
    if version not in BAG_VERSIONS:
        raise OdokitInputError(f"Expected `bag_version` in {BAG_VERSIONS}, got {version!r}")
    plugin = rb.rosbag2.StoragePlugin.MCAP if storage == "mcap" else None
    kw = {} if plugin is None else {"storage_plugin": plugin}
    return rb.rosbag2.Writer(path, version=version, **kw)


# the stamps a bag can hold, integer ns: a ROS 1 time is two uint32 (seconds from 1970 on),
# a ROS 2 builtin_interfaces/Time an int32 of seconds (rosbag2 stores int64 ns)
STAMP_RANGE_NS = {True: (0, 2**32 * NS - 1), False: (-(2**31) * NS, 2**31 * NS - 1)}


def _stamps(t: ArrayLike, n: int, ros1: bool = False) -> list[int]:
    a = np.asarray(t)
    if a.shape != (n,):
        raise OdokitInputError(f"Expected `t` to have shape ({n},) like `poses`, got {a.shape}")
    if np.issubdtype(a.dtype, np.integer):
        out = [int(v) for v in a]
    elif not np.all(np.isfinite(a)):
        raise OdokitInputError("Expected `t` to be finite")
    else:
        out = [round(float(v) * NS) for v in a]
    low, high = STAMP_RANGE_NS[ros1]
    bad = next((k for k, ns in enumerate(out) if not low <= ns <= high), None)
    if bad is not None:
        what = "ROS 1 bag (seconds from 1970 as uint32)" if ros1 else "ROS 2 stamp (int32 s)"
        hint = ": write a ROS 2 bag (an output not ending in .bag)" if ros1 else ""
        raise OdokitInputError(
            f"Expected every stamp to fit a {what}, got {out[bad] / NS:.9g} s at message "
            f"{bad}{hint}"
        )
    return out


def _check_arrays(
    poses: FloatArray,
    covs: FloatArray,
    twists: FloatArray | None,
    twist_covs: FloatArray | None,
    unobserved: float,
    storage: str,
) -> int:
    n = np.shape(poses)[0] if np.ndim(poses) == 2 else -1
    if np.shape(poses) != (n, 3):
        raise OdokitInputError(f"Expected `poses` to have shape (N, 3), got {np.shape(poses)}")
    if np.shape(covs) != (n, 3, 3):
        raise OdokitInputError(f"Expected `covs` to have shape ({n}, 3, 3), got {np.shape(covs)}")
    if not (np.isfinite(unobserved) and unobserved > 0):
        raise OdokitInputError(f"Expected `unobserved_variance` > 0, got {unobserved!r}")
    for name, a, shape in (("twists", twists, (n, 2)), ("twist_covs", twist_covs, (n, 2, 2))):
        if a is not None and np.shape(a) != shape:
            raise OdokitInputError(f"Expected `{name}` to have shape {shape}, got {np.shape(a)}")
    if storage not in STORAGES:
        raise OdokitInputError(f"Expected `storage` in {STORAGES}, got {storage!r}")
    return n


def write_odometry(
    path: str | Path,
    t: ArrayLike,
    poses: FloatArray,
    covs: FloatArray,
    *,
    topic: str = "/odom",
    frame_id: str = "odom",
    child_frame_id: str = "base_link",
    unobserved_variance: float = 1e6,
    force: bool = False,
    twists: FloatArray | None = None,
    twist_covs: FloatArray | None = None,
    tf_topic: str | None = "/tf",
    storage: str = "sqlite3",
    bag_version: int = HUMBLE_BAG_VERSION,
) -> Path:
    """A bag of ``nav_msgs/Odometry`` and ``tf2_msgs/TFMessage``, one of each per pose.

    ``t``: stamps, integer nanoseconds (exact; what :func:`read_joint_states` gives in
    ``stamp_ns``) or float seconds (rounded to the nanosecond). ``twists`` (N, 2)
    ``[v, omega]`` in the body frame and ``twist_covs`` (N, 2, 2) fill the twist; where a
    row is NaN (the first message, before any interval) the twist covariance is marked
    unknown (``covariance[0] = -1``). ``tf_topic=None`` writes no transforms. ``storage``:
    ``"sqlite3"`` or ``"mcap"`` (ROS 2 only). ``bag_version``: the rosbag2 metadata
    version (:data:`BAG_VERSIONS`; the default 8 is the newest ROS 2 Humble opens). An
    ``topic`` and ``tf_topic`` must be fully qualified ROS topic names (:func:`check_topic`)
    and differ; a write that fails (the disk is full) is an ``OutputError`` naming ``path``.
    An existing bag at ``path`` is replaced
    only with ``force``; anything else there is never deleted
    (:func:`odokit.io.outputs.check_output`, kind ``"rosbag"``).
    """
    p = Path(path)
    ros1 = p.suffix == ".bag"
    n = _check_arrays(poses, covs, twists, twist_covs, unobserved_variance, storage)
    if ros1 and storage != "sqlite3":
        raise OdokitInputError(f"`storage` {storage!r} is for ROS 2 bags; {p} is ROS 1 (.bag)")
    if not ros1 and bag_version not in BAG_VERSIONS:
        raise OdokitInputError(f"Expected `bag_version` in {BAG_VERSIONS}, got {bag_version!r}")
    stamps = _stamps(t, n, ros1)
    check_topic(topic, "topic")
    if tf_topic is not None and check_topic(tf_topic, "tf_topic") == topic:
        raise OdokitInputError(
            f"`topic` and `tf_topic` are both {topic}: Odometry and TFMessage need two topics"
        )
    check_output(p, kind="rosbag", force=force)
    store = _typestore(ros1)
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    uv = unobserved_variance
    with (
        _write_errors(p),
        atomic_dir(p, create=False, force=force, kind="rosbag") as tmp,
        _writer(tmp, ros1, storage, bag_version) as writer,
    ):
        odom = writer.add_connection(topic, "nav_msgs/msg/Odometry", typestore=store)
        tf = None
        if tf_topic is not None:
            tf = writer.add_connection(tf_topic, "tf2_msgs/msg/TFMessage", typestore=store)
        frames = {"frame_id": frame_id, "child_frame_id": child_frame_id}
        for k, ns in enumerate(stamps):
            seq = k if ros1 else None
            tw = None if twists is None else twists[k]
            tc = None if twist_covs is None else twist_covs[k]
            msg = odometry_message(
                store.types,
                ns,
                poses[k],
                covs[k],
                tw,
                tc,
                seq=seq,
                unobserved_variance=uv,
                **frames,
            )
            writer.write(odom, ns, ser(msg, "nav_msgs/msg/Odometry"))
            if tf is not None:
                m = tf_message(store.types, ns, poses[k], seq=seq, **frames)
                writer.write(tf, ns, ser(m, "tf2_msgs/msg/TFMessage"))
    return p


@contextlib.contextmanager
def _write_errors(p: Path) -> Iterator[None]:
    """A write that fails (the disk is full: ENOSPC, SQLite's "database or disk is full",
    rosbags' WriterError) as an OutputError naming the bag."""
    try:
        yield
    except (OSError, sqlite3.Error) as exc:
        raise OutputError(f"{p}: cannot write the bag: {_reason(exc)}") from exc
    except Exception as exc:
        rb = _rosbags()
        if isinstance(exc, rb.rosbag1.WriterError | rb.rosbag2.WriterError):
            raise OutputError(f"{p}: cannot write the bag: {_reason(exc)}") from exc
        raise


def _reason(exc: BaseException) -> str:
    """The system's reason for a failed write, without the temporary's name."""
    while exc.__cause__ is not None or exc.__context__ is not None:
        inner = exc.__cause__ or exc.__context__
        if not isinstance(inner, OSError | sqlite3.Error):
            break
        exc = inner
    if isinstance(exc, OSError):
        return str(exc.strerror or exc)
    return str(exc)


def write_joint_states(
    path: str | Path,
    log: JointLog,
    left_joint: str,
    right_joint: str,
    topic: str = "/joint_states",
) -> Path:
    """A bag of ``sensor_msgs/JointState`` (for tests and examples), stamped
    ``log.stamp_ns``."""
    p = Path(path)
    ros1 = p.suffix == ".bag"
    store = _typestore(ros1)
    T = store.types
    js = "sensor_msgs/msg/JointState"
    ser = store.serialize_ros1 if ros1 else store.serialize_cdr
    with _writer(p, ros1, "sqlite3") as writer:
        conn = writer.add_connection(topic, js, typestore=store)
        for k, ns in enumerate(log.stamp_ns):
            kw = {"seq": k} if ros1 else {}
            sec, nsec = divmod(int(ns), NS)
            stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
            msg = T[js](
                header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="", **kw),
                name=[left_joint, right_joint],
                position=np.array([log.left[k], log.right[k]]),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            writer.write(conn, int(ns), ser(msg, js))
    return p

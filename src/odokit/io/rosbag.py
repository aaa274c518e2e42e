"""ROS 1 and ROS 2 bags through the ``rosbags`` package (optional extra ``ros``).

In: ``sensor_msgs/JointState`` messages; the two wheel joints' positions (rad, names
configurable) times the wheel radii give the wheel distances. Out: ``nav_msgs/Odometry``
whose ``pose.covariance`` (6 x 6, row-major over x, y, z, roll, pitch, yaw) carries the
propagated covariance: x, y, yaw and their correlations from odokit, the unobserved z,
roll, pitch set to ``unobserved_variance`` (1e6 by default, as drivers' configurations
do), and the twist over each interval with its covariance
(:class:`odokit.core.online.OdometryEstimator`'s model). A path ending in ``.bag`` is
written as ROS 1, anything else as a ROS 2 bag folder.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from odokit._validation import FloatArray
from odokit.errors import OdokitInputError

__all__ = ["JointLog", "read_joint_states", "write_joint_states", "write_odometry"]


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
    t: FloatArray  # s
    left: FloatArray  # rad
    right: FloatArray  # rad


def read_joint_states(
    path: str | Path, left_joint: str, right_joint: str, topic: str | None = None
) -> JointLog:
    """Wheel joint positions from the JointState messages of a ROS 1 or ROS 2 bag."""
    rb = _rosbags()
    p = Path(path)
    if not p.exists():
        raise OdokitInputError(f"{p}: no such bag")
    t, lft, rgt = [], [], []
    try:
        with rb.highlevel.AnyReader([p]) as reader:
            conns = [
                c
                for c in reader.connections
                if c.msgtype in ("sensor_msgs/msg/JointState", "sensor_msgs/JointState")
                and (topic is None or c.topic == topic)
            ]
            if not conns:
                raise OdokitInputError(
                    f"{p}: no sensor_msgs/JointState messages" + (f" on {topic}" if topic else "")
                )
            for conn, _, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                names = list(msg.name)
                if left_joint not in names or right_joint not in names:
                    raise OdokitInputError(
                        f"{p}: JointState without joints {left_joint!r} and {right_joint!r} "
                        f"(has {names})"
                    )
                t.append(msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec)
                lft.append(float(msg.position[names.index(left_joint)]))
                rgt.append(float(msg.position[names.index(right_joint)]))
    except OdokitInputError:
        raise
    except Exception as exc:
        raise OdokitInputError(f"{p}: cannot read the bag: {exc}") from exc
    tt = np.array(t)
    if tt.size < 2:
        raise OdokitInputError(f"{p}: fewer than 2 JointState messages")
    if np.any(np.diff(tt) < 0):
        raise OdokitInputError(f"{p}: JointState stamps go backward")
    return JointLog(tt, np.array(lft), np.array(rgt))


def _stores(path: Path) -> tuple[Any, Any, bool]:
    rb = _rosbags()
    ros1 = path.suffix == ".bag"
    store = rb.typesys.get_typestore(
        rb.typesys.Stores.ROS1_NOETIC if ros1 else rb.typesys.Stores.ROS2_HUMBLE
    )
    writer = rb.rosbag1.Writer(path) if ros1 else rb.rosbag2.Writer(path, version=9)
    return store, writer, ros1


def _header(store: Any, t: float, frame_id: str, ros1: bool) -> Any:
    kw = {"seq": 0} if ros1 else {}
    return store.types["std_msgs/msg/Header"](stamp=_stamp(store, t), frame_id=frame_id, **kw)


def _stamp(store: Any, t: float) -> Any:
    sec = int(np.floor(t))
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))


def write_odometry(
    path: str | Path,
    t: FloatArray,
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
) -> Path:
    """A bag of ``nav_msgs/Odometry``, one message per pose.

    ``twists`` (N, 2) ``[v, omega]`` in the body frame and ``twist_covs`` (N, 2, 2) fill
    the twist; where a row is NaN (the first message, before any interval) the twist
    covariance is marked unknown (``covariance[0] = -1``).
    """
    p = Path(path)
    if p.exists() and not force:
        raise OdokitInputError(f"{p} exists; pass --force to overwrite it")
    if p.exists():
        import shutil

        shutil.rmtree(p) if p.is_dir() else p.unlink()
    store, writer, ros1 = _stores(p)
    T = store.types
    odom_type = "nav_msgs/msg/Odometry"
    with writer:
        conn = writer.add_connection(topic, odom_type, typestore=store)
        for k in range(t.shape[0]):
            c = np.zeros((6, 6))
            c[2, 2] = c[3, 3] = c[4, 4] = unobserved_variance
            idx = [0, 1, 5]
            c[np.ix_(idx, idx)] = covs[k]
            half = 0.5 * poses[k, 2]
            pose = T["geometry_msgs/msg/PoseWithCovariance"](
                pose=T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=poses[k, 0], y=poses[k, 1], z=0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](
                        x=0.0, y=0.0, z=np.sin(half), w=np.cos(half)
                    ),
                ),
                covariance=c.ravel(),
            )
            vec = T["geometry_msgs/msg/Vector3"]
            tw = np.zeros((6, 6))
            v = w = 0.0
            if twists is None or twist_covs is None or not np.all(np.isfinite(twists[k])):
                tw[0, 0] = -1.0
            else:
                v, w = float(twists[k, 0]), float(twists[k, 1])
                tw[1, 1] = tw[2, 2] = tw[3, 3] = tw[4, 4] = unobserved_variance
                tw[np.ix_([0, 5], [0, 5])] = twist_covs[k]
            twist = T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](
                    linear=vec(x=v, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=w)
                ),
                covariance=tw.ravel(),
            )
            header = _header(store, float(t[k]), frame_id, ros1)
            msg = T[odom_type](header=header, child_frame_id=child_frame_id, pose=pose, twist=twist)
            data = (
                store.serialize_ros1(msg, odom_type)
                if ros1
                else store.serialize_cdr(msg, odom_type)
            )
            writer.write(conn, round(float(t[k]) * 1e9), data)
    return p


def write_joint_states(
    path: str | Path,
    log: JointLog,
    left_joint: str,
    right_joint: str,
    topic: str = "/joint_states",
) -> Path:
    """A bag of ``sensor_msgs/JointState`` (for tests and examples)."""
    p = Path(path)
    store, writer, ros1 = _stores(p)
    T = store.types
    js = "sensor_msgs/msg/JointState"
    with writer:
        conn = writer.add_connection(topic, js, typestore=store)
        for k in range(log.t.shape[0]):
            header = _header(store, float(log.t[k]), "", ros1)
            msg = T[js](
                header=header,
                name=[left_joint, right_joint],
                position=np.array([log.left[k], log.right[k]]),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            data = store.serialize_ros1(msg, js) if ros1 else store.serialize_cdr(msg, js)
            writer.write(conn, round(float(log.t[k]) * 1e9), data)
    return p

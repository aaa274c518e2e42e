"""odokit's /odom as the odometry source of robot_localization's ``ekf_node``.

robot_localization (cra-ros-pkg, ``params/ekf.yaml``, ``src/ros_filter.cpp``) fuses an
odometry topic ``odom0`` by the 15 booleans of ``odom0_config``, in the order x, y, z,
roll, pitch, yaw, vx, vy, vz, vroll, vpitch, vyaw, ax, ay, az. For odokit's
``nav_msgs/Odometry`` beside an IMU, :func:`ekf_yaml` fuses **vx and vyaw only**:

- not the pose (x, y, yaw): odokit's pose covariance is that of the *accumulated* error,
  so two consecutive poses carry almost the same error; the EKF takes each measurement's
  error as independent of the others' and would count that one error again with every
  message, its covariance shrinking far below the truth. The twist of each message is the
  motion over its own interval, whose wheel errors are independent of the other
  intervals' (Chong & Kleeman eq. 4), with that interval's covariance: exactly the kind
  of measurement the filter assumes. The EKF integrates it into its own pose, and with an
  IMU's yaw rate (``imu0``: vyaw) corrects the heading, which is where wheel odometry is
  weakest.
- not vy, z, roll, pitch and their rates: odokit does not observe them (their variance is
  ``unobserved_variance``, 1e6); ``two_d_mode: true`` keeps the filter planar.
- ``odom0_differential: false``: differential mode turns *pose* data into velocities by
  differencing; no pose is fused (and odokit's own twist is that difference already,
  with the right covariance). ``odom0_relative: false``: likewise only about pose data.

The EKF then publishes ``odom -> base_link`` itself (``publish_tf: true``, ``world_frame``
odom): run odokit's node with ``no_tf:=true`` so that one node alone publishes it.
"""

from __future__ import annotations

from odokit.io.nav2 import check_ros_name

__all__ = ["IMU0_CONFIG", "ODOM0_CONFIG", "ekf_yaml"]

HEADER = "# odokit export robot-localization"
FIELDS = (
    "x", "y", "z", "roll", "pitch", "yaw",
    "vx", "vy", "vz", "vroll", "vpitch", "vyaw",
    "ax", "ay", "az",
)  # fmt: skip
ODOM0_CONFIG = tuple(f in ("vx", "vyaw") for f in FIELDS)
IMU0_CONFIG = tuple(f == "vyaw" for f in FIELDS)


def _bools(values: tuple[bool, ...]) -> str:
    rows = [", ".join(str(v).lower() for v in values[i : i + 3]) for i in range(0, 15, 3)]
    return "[" + ",\n                   ".join(rows) + "]"


def ekf_yaml(
    *,
    node: str = "ekf_filter_node",
    odom_topic: str = "/odom",
    imu_topic: str | None = "/imu",
    odom_frame: str = "odom",
    base_link_frame: str = "base_link",
    frequency: float = 30.0,
    source: str = "",
) -> str:
    """robot_localization ``ekf_node``'s parameter file (ROS 2 YAML): odokit's /odom as
    ``odom0`` (module docstring) and, unless ``imu_topic`` is None, an IMU's yaw rate as
    ``imu0``."""
    check_ros_name(node, "node")
    check_ros_name(odom_topic, "odom_topic", topic=True)
    check_ros_name(odom_frame, "odom_frame")
    check_ros_name(base_link_frame, "base_link_frame")
    if imu_topic is not None:
        check_ros_name(imu_topic, "imu_topic", topic=True)
    lines = [
        HEADER + (f" of {source}" if source else ""),
        "# odokit's nav_msgs/Odometry as robot_localization's odometry source: fuse vx and",
        "# vyaw (each interval's twist, independent errors, honest covariance), not the pose",
        "# (its error is accumulated: consecutive poses share it, and the EKF would take them",
        "# as independent and grow overconfident). Differential and relative modes concern",
        "# pose data only: off. The EKF publishes odom -> base_link: run odokit's node with",
        "# no_tf:=true. Order of the *_config lists: x y z, roll pitch yaw, vx vy vz,",
        "# vroll vpitch vyaw, ax ay az.",
        f"{node}:",
        "  ros__parameters:",
        f"    frequency: {float(frequency)!r}",
        "    two_d_mode: true",
        "    publish_tf: true",
        f"    odom_frame: {odom_frame}",
        f"    base_link_frame: {base_link_frame}",
        f"    world_frame: {odom_frame}",
        f"    odom0: {odom_topic}",
        f"    odom0_config: {_bools(ODOM0_CONFIG)}",
        "    odom0_differential: false",
        "    odom0_relative: false",
        "    odom0_queue_size: 10",
    ]
    if imu_topic is not None:
        lines += [
            f"    imu0: {imu_topic}",
            f"    imu0_config: {_bools(IMU0_CONFIG)}",
            "    imu0_differential: false",
            "    imu0_relative: false",
            "    imu0_queue_size: 10",
            "    imu0_remove_gravitational_acceleration: true",
        ]
    return "\n".join(lines) + "\n"

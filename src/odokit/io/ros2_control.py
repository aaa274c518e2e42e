"""From calibration to the robot: ros2_control's ``diff_drive_controller`` parameters.

:func:`diff_drive_parameters` turns a calibrated robot (and its wheel noise) into the
controller's parameters; :func:`to_yaml` lays them out as a ROS 2 parameter file::

    diff_drive_controller:
      ros__parameters:
        wheel_separation: ...

The controller's odometry uses ``wheel_separation_multiplier * wheel_separation`` as the
wheel base and ``left_wheel_radius_multiplier * wheel_radius`` (right likewise) as the
wheel radii (:func:`geometry`). Without a nominal robot, ``wheel_radius`` is the mean of
the calibrated radii and the multipliers carry their difference (separation multiplier
1); with one, the nominal values are written and the multipliers are the calibration.

Covariances: the controller publishes constant diagonals, ``pose_covariance_diagonal``
and ``twist_covariance_diagonal`` (x, y, z, roll, pitch, yaw). A constant is a
compromise: the real pose covariance grows with the distance driven (Chong & Kleeman
eq. 25) and the twist covariance with the speed. odokit writes, at a stated speed ``V``
driving straight and update rate ``HZ``: the pose covariance that one update adds
(``V / HZ`` per wheel, eq. 25) and the covariance of the twist over one update
(:func:`odokit.core.online.twist`); the unobserved z, roll, pitch (and vy, vz, wx, wy)
get ``unobserved_variance``. What odokit publishes instead, per message, is the
propagated pose covariance and the twist covariance of each interval
(``odokit ros-odometry``, and the node of ``docs/ros2_node.md``).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odokit.core.checks import finite_result, named, overflow_guard
from odokit.core.chong_kleeman import arc_covariance
from odokit.core.error_model import ErrorModel, WheelNoise, robot_noise
from odokit.core.online import twist
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError
from odokit.io.outputs import ROS2_CONTROL_HEADER, atomic_file, check_output

__all__ = [
    "HEADER",
    "DiffDriveParameters",
    "check_joint_name",
    "check_node_name",
    "diff_drive_parameters",
    "geometry",
    "to_yaml",
    "write_diff_drive_yaml",
]

HEADER = ROS2_CONTROL_HEADER
# a ROS 2 node name (rmw_validate_node_name): not empty, alphanumerics and "_", not
# starting with a digit, at most 255 characters; the controller is a node of that name
_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
NODE_NAME_MAX = 255
JOINT_NAME_MAX = 255
# plain words that YAML 1.1 readers take for a boolean or null: quoted as keys
_YAML_WORDS = frozenset("y yes n no true false on off null".split())


def _shown(v: object, n: int = 40) -> str:
    """``repr(v)`` cut to about ``n`` characters, for a message."""
    r = repr(v)
    return r if len(r) <= n else r[: n - 3] + "..."


def check_node_name(name: object, what: str = "controller") -> str:
    """``name`` if it is a valid ROS 2 node name (the controller is a node of its name),
    else an :class:`OdokitInputError` naming ``what``."""
    if not isinstance(name, str) or not _NODE_NAME.fullmatch(name) or len(name) > NODE_NAME_MAX:
        raise OdokitInputError(
            f'`{what}` must be a ROS 2 node name (letters, digits and "_", not starting '
            f"with a digit, 1 to {NODE_NAME_MAX} characters), got {_shown(name)}"
        )
    return name


def check_joint_name(name: object, what: str) -> str:
    """``name`` if it is a joint name odokit can write: printable text (no line breaks,
    tabs or control characters), 1 to 255 characters, not starting or ending with a
    space; else an :class:`OdokitInputError` naming ``what``."""
    if (
        not isinstance(name, str)
        or not name
        or len(name) > JOINT_NAME_MAX
        or not name.isprintable()
        or name != name.strip()
    ):
        raise OdokitInputError(
            f"`{what}` must be a joint name (printable, no line breaks, 1 to "
            f"{JOINT_NAME_MAX} characters, no leading or trailing space), got {_shown(name)}"
        )
    return name


def _quoted(s: str) -> str:
    """A YAML single-quoted scalar of ``s``, printable text: inside single quotes YAML
    (1.1 and 1.2) takes every printable character literally except the quote, written
    twice; line breaks, the only other special case, are refused by the checks."""
    if not s.isprintable():
        raise OdokitInputError(f"cannot write {_shown(s)} in YAML: not printable")
    return "'" + s.replace("'", "''") + "'"


def _key(s: str) -> str:
    """A mapping key: a node name as is, quoted where YAML would read a boolean or null."""
    return _quoted(s) if s.lower() in _YAML_WORDS else s


@dataclass(frozen=True)
class DiffDriveParameters:
    """The ``diff_drive_controller`` parameters odokit sets (names as the controller's)."""

    left_wheel_names: tuple[str, ...]
    right_wheel_names: tuple[str, ...]
    wheel_separation: float
    wheel_radius: float
    wheel_separation_multiplier: float
    left_wheel_radius_multiplier: float
    right_wheel_radius_multiplier: float
    publish_rate: float
    pose_covariance_diagonal: tuple[float, ...]
    twist_covariance_diagonal: tuple[float, ...]
    speed: float  # m/s, the speed the covariances are computed at (not a parameter)


def _positive(v: float, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
        raise OdokitInputError(f"Expected `{name}` > 0 and finite, got {v!r}")
    return float(v)


def diff_drive_parameters(
    robot: DiffDrive,
    noise: WheelNoise | ErrorModel | None,
    *,
    speed: float = 0.5,
    rate: float = 50.0,
    nominal: DiffDrive | None = None,
    left_joint: str = "left_wheel_joint",
    right_joint: str = "right_wheel_joint",
    unobserved_variance: float = 1e6,
) -> DiffDriveParameters:
    """The controller's parameters of a calibrated ``robot`` (module docstring)."""
    speed, rate = _positive(speed, "speed"), _positive(rate, "rate")
    check_joint_name(left_joint, "left_joint")
    check_joint_name(right_joint, "right_joint")
    uv = _positive(unobserved_variance, "unobserved_variance")
    wheels, slip = robot_noise(noise)
    if noise is None or (wheels.k_left == 0.0 and wheels.k_right == 0.0):
        raise OdokitInputError(
            "`noise`: the robot has no error model (no [noise] table, or k_left = k_right "
            "= 0), so the covariances would be zero: calibrate the robot with `odokit "
            "calibrate robot --optiodom DIR ... -o FILE` (or add [noise] with k_left, k_right "
            "in m^1/2)"
        )
    rl, rr = robot.left_diameter / 2, robot.right_diameter / 2
    ref = robot if nominal is None else nominal
    separation = ref.wheel_base
    radius = (ref.left_diameter + ref.right_diameter) / 4
    b = robot.wheel_base
    with overflow_guard():  # checked below, naming --speed and --rate: never nan or zeros
        d = speed / rate  # per wheel and update
        dt = 1.0 / rate
    if not (np.isfinite(d) and d > 0.0 and np.isfinite(dt) and dt > 0.0):
        raise OdokitInputError(
            f"Expected `speed` / `rate` (the distance per update, m) and 1 / `rate` (s) to be "
            f"finite and > 0 in float64, got speed {speed:.3g} m/s and rate {rate:.3g} Hz"
        )
    try:
        with overflow_guard():
            pose = arc_covariance(d, d, b, wheels.k_left, wheels.k_right)  # C & K eq. 25
            var_l, var_r = wheels.variances(np.array([d]), np.array([d]))
            _, tc = twist(np.array([d]), np.array([d]), np.array([dt]), b, var_l, var_r, slip)
            # the slip terms at the nominal straight motion: only the distance noise per
            # metre acts (no turning), a distance error of variance along^2 d per update
            pose[0, 0] += float(slip.input_variances(d, 0.0)[0])
        covs = np.concatenate([pose.ravel(), np.asarray(tc).ravel()])
        finite_result(covs, "covariance", named("speed", "rate", "k_left", "k_right"))
    except OdokitInputError as exc:  # name the options the user gave, not the internals
        raise OdokitInputError(
            f"Expected `speed` {speed:.3g} m/s and `rate` {rate:.3g} Hz to give finite "
            f"covariances per update (distance {d:.3g} m, period {dt:.3g} s): {exc}"
        ) from exc
    if pose[0, 0] <= 0.0 or tc[0, 0, 0] <= 0.0:  # underflow: a zero variance is no model
        raise OdokitInputError(
            f"Expected `speed` {speed:.3g} m/s and `rate` {rate:.3g} Hz to give variances "
            f"> 0 per update, got {pose[0, 0]:.3g} m^2 (underflow): choose a plausible speed "
            "and update rate"
        )
    return DiffDriveParameters(
        (left_joint,),
        (right_joint,),
        separation,
        radius,
        b / separation,
        rl / radius,
        rr / radius,
        rate,
        (float(pose[0, 0]), float(pose[1, 1]), uv, uv, uv, float(pose[2, 2])),
        (float(tc[0, 0, 0]), uv, uv, uv, uv, float(tc[0, 1, 1])),
        speed,
    )


def geometry(params: DiffDriveParameters) -> tuple[float, float, float]:
    """``(wheel_base, left_radius, right_radius)`` as the controller's odometry uses them."""
    return (
        params.wheel_separation_multiplier * params.wheel_separation,
        params.left_wheel_radius_multiplier * params.wheel_radius,
        params.right_wheel_radius_multiplier * params.wheel_radius,
    )


def _num(v: float) -> str:
    """A float YAML 1.1 and 1.2 readers both take as a float (``1.0e-06``, not ``1e-06``)."""
    s = repr(float(v))
    if "e" in s and "." not in s.split("e")[0]:
        m, e = s.split("e")
        s = f"{m}.0e{e if e[0] in '+-' else '+' + e}"
    return s


def to_yaml(
    params: DiffDriveParameters, *, controller: str = "diff_drive_controller", source: str = ""
) -> str:
    """The ROS 2 parameter file (YAML) of ``params``, with comments on the covariances."""
    p = params
    check_node_name(controller)
    for what, names in (("left_joint", p.left_wheel_names), ("right_joint", p.right_wheel_names)):
        for n in names:
            check_joint_name(n, what)
    if not source.isprintable():  # a comment ends at a line break: the path escaped
        source = repr(source)
    d = p.speed / p.publish_rate
    unobserved = p.pose_covariance_diagonal[2]
    lines = [
        f"{HEADER}" + (f" of {source}" if source else ""),
        "# Geometry: the controller uses wheel_separation_multiplier * wheel_separation and",
        "# *_wheel_radius_multiplier * wheel_radius; these reproduce the calibrated odometry.",
        f"# Covariances at {p.speed:g} m/s straight and {p.publish_rate:g} Hz ({d:g} m per wheel "
        "and update),",
        "# from the robot's wheel noise (Chong & Kleeman eq. 4): the pose covariance that one",
        "# update adds, and the covariance of the twist over one update. A constant covariance",
        "# is a compromise: the real pose covariance grows with the distance driven and the",
        "# twist's with the speed. odokit publishes instead the propagated pose covariance and",
        "# each interval's twist covariance in every message (odokit ros-odometry, and the",
        "# node of odokit's docs/ros2_node.md); when fusing this controller's odometry, fuse",
        "# its twist.",
        f"# z, roll, pitch (and vy, vz, wx, wy) are unobserved: {_num(unobserved)}.",
        f"{_key(controller)}:",
        "  ros__parameters:",
        f"    left_wheel_names: [{', '.join(_quoted(n) for n in p.left_wheel_names)}]",
        f"    right_wheel_names: [{', '.join(_quoted(n) for n in p.right_wheel_names)}]",
    ]
    for name in (
        "wheel_separation",
        "wheel_radius",
        "wheel_separation_multiplier",
        "left_wheel_radius_multiplier",
        "right_wheel_radius_multiplier",
        "publish_rate",
    ):
        lines.append(f"    {name}: {_num(getattr(p, name))}")
    for name in ("pose_covariance_diagonal", "twist_covariance_diagonal"):
        values = ", ".join(_num(float(f"{v:.6g}")) for v in getattr(p, name))
        lines.append(f"    {name}: [{values}]  # 6 significant digits")
    return "\n".join(lines) + "\n"


def write_diff_drive_yaml(
    path: str | Path,
    text: str,
    *,
    force: bool = False,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
) -> Path:
    """Write :func:`to_yaml`'s text to ``path`` (atomically). An existing file is replaced
    only with ``force`` and only if it is an earlier odokit export (its first line), never
    a symbolic link (:func:`odokit.io.outputs.check_output`, kind ``ros2-control``); the
    output may be none of ``inputs``."""
    p = check_output(path, kind="ros2-control", force=force, inputs=inputs)
    with atomic_file(p, force=force, kind="ros2-control") as fh:
        fh.write(text)
    return p

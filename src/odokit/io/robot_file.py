"""Robot description files (TOML).

    # odokit robot description
    wheel_base = 0.2          # m
    left_diameter = 0.084     # m
    right_diameter = 0.084    # m
    ticks_per_rev = 2796.8    # encoder ticks per wheel revolution

    [noise]
    k_left = 0.001            # m^1/2 (Chong & Kleeman eq. 4)
    k_right = 0.001
    turn_heading = 0.01       # rad^1/2 (optional: SlipNoise)

    [limits]                  # optional: what the robot can do (odokit.core.plausibility)
    wheel_speed = 2.0         # m/s

The ``[noise]`` table is the error model: the wheel noise ``k_left, k_right`` (required)
and, optionally, the :class:`~odokit.core.error_model.SlipNoise` terms ``along`` (m^1/2),
``turn_along`` (m/rad^1/2) and ``turn_heading`` (rad^1/2); absent ones are 0. A file
without ``[noise]`` (what ``calibrate umbmark`` and ``calibrate trajectory`` write)
describes the geometry only, and the commands that compute a covariance refuse it unless
told ``--no-noise``. A key that is not one of
:data:`GEOMETRY_KEYS`, :data:`OPTIONAL_GEOMETRY_KEYS` or (in ``[noise]``)
:data:`NOISE_KEYS`, or a value that is not a number, is an error naming the file and key.

The geometry is in metres: a wheel more than 5 m across or a wheel base over 20 m is
refused as written in mm (:func:`odokit.core.plausibility.check_geometry`). The optional
``[limits]`` table bounds the robot's motion, :data:`LIMIT_KEYS` (defaults:
:class:`~odokit.core.plausibility.MotionLimits`); a log that exceeds them is refused.

Read with :func:`read_robot`, written by ``odokit calibrate ... --write-robot FILE``
(:func:`write_robot`, which never replaces a file unless told to).
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from odokit.core.error_model import ErrorModel, SlipNoise, WheelNoise, robot_noise
from odokit.core.plausibility import DEFAULT_LIMITS, MotionLimits, check_geometry
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError
from odokit.io.outputs import atomic_file, check_output

__all__ = ["RobotFile", "read_robot", "write_robot"]


# the keys a robot file may hold, each once: geometry (required unless marked optional)
GEOMETRY_KEYS = ("wheel_base", "left_diameter", "right_diameter", "ticks_per_rev")
OPTIONAL_GEOMETRY_KEYS = ("ticks_per_rev_right",)
# the [noise] table: the error model's terms (required: both wheels' k of eq. 4; the
# SlipNoise terms optional), each with its unit as written
WHEEL_NOISE_KEYS = ("k_left", "k_right")
SLIP_NOISE_KEYS = ("along", "turn_along", "turn_heading")
NOISE_KEYS = WHEEL_NOISE_KEYS + SLIP_NOISE_KEYS
REQUIRED_NOISE_KEYS = ("k_left", "k_right")
NOISE_UNITS = {
    "k_left": "m^1/2",
    "k_right": "m^1/2",
    "along": "m^1/2",
    "turn_along": "m/rad^1/2",
    "turn_heading": "rad^1/2",
}
# the [limits] table (optional, each key optional): MotionLimits' bounds, with their units
LIMIT_KEYS = {
    "wheel_speed": "m/s",
    "turn_rate": "rad/s",
    "wheel_acceleration": "m/s^2",
    "sample_interval": "s",
}
HOW_TO_GET_NOISE = (
    "fit the noise constants with `odokit calibrate noise --optiodom DIR ... "
    "--write-robot FILE` (or add a [noise] table with k_left, k_right in m^1/2)"
)


@dataclass(frozen=True)
class RobotFile:
    """A robot file's content: the geometry and, when the file has a ``[noise]`` table,
    the error model (``noise`` None otherwise: no covariance can be computed from it):
    a WheelNoise when the file gives no nonzero SlipNoise term, else
    ``WheelNoise(...) + SlipNoise(...)``; the bounds of its motion, ``limits`` (its
    ``[limits]`` table, the defaults where it has none)."""

    robot: DiffDrive
    noise: WheelNoise | ErrorModel | None
    limits: MotionLimits = DEFAULT_LIMITS


def read_robot(path: str | Path) -> RobotFile:
    """The robot description of a TOML file (module docstring).

    Raises :class:`~odokit.errors.OdokitInputError` naming the file for a file that
    cannot be read or is not UTF-8 TOML, a missing or unknown key (with the known keys),
    or a value that is not a number (``true`` is not 1).
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise OdokitInputError(f"{p}: cannot read the robot file: {exc.strerror}") from exc
    try:
        data = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise OdokitInputError(f"{p}: the robot file is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise OdokitInputError(f"{p}: not valid TOML: {exc}") from exc
    known = (*GEOMETRY_KEYS, *OPTIONAL_GEOMETRY_KEYS, "noise", "limits")
    _check_keys(p, data, known, GEOMETRY_KEYS, "robot file")
    geometry = {k: _number(p, data, k, k) for k in known[:-2] if k in data}
    try:
        robot = check_geometry(DiffDrive(**geometry))
    except OdokitInputError as exc:
        raise type(exc)(f"{p}: {exc}") from exc
    limits = _limits(p, data.get("limits", {}))
    if "noise" not in data:
        return RobotFile(robot, None, limits)
    table = data["noise"]
    if not isinstance(table, dict):
        raise OdokitInputError(f"{p}: `noise` must be a table ([noise]), got {table!r}")
    _check_keys(p, table, NOISE_KEYS, REQUIRED_NOISE_KEYS, "[noise]")
    terms = {k: _number(p, table, k, f"noise.{k}") for k in NOISE_KEYS if k in table}
    try:
        wheels = WheelNoise(**{k: v for k, v in terms.items() if k in WHEEL_NOISE_KEYS})
        slip = SlipNoise(**{k: v for k, v in terms.items() if k in SLIP_NOISE_KEYS})
    except OdokitInputError as exc:
        raise OdokitInputError(f"{p}: [noise]: {exc}") from exc
    return RobotFile(robot, wheels + slip if slip else wheels, limits)


def _limits(p: Path, table: object) -> MotionLimits:
    if not isinstance(table, dict):
        raise OdokitInputError(f"{p}: `limits` must be a table ([limits]), got {table!r}")
    _check_keys(p, table, tuple(LIMIT_KEYS), (), "[limits]")
    values = {k: _number(p, table, k, f"limits.{k}") for k in table}
    try:
        return MotionLimits(**values)
    except OdokitInputError as exc:
        raise OdokitInputError(f"{p}: [limits]: {exc}") from exc


def _check_keys(
    p: Path, table: dict[str, object], known: tuple[str, ...], need: tuple[str, ...], what: str
) -> None:
    unknown = [k for k in table if k not in known]
    if unknown:
        raise OdokitInputError(
            f"{p}: unknown key(s) {', '.join(map(repr, unknown))} in the {what} "
            f"(known: {', '.join(known)})"
        )
    missing = [k for k in need if k not in table]
    if missing:
        hint = f"; {HOW_TO_GET_NOISE}" if what == "[noise]" else ""
        raise OdokitInputError(f"{p}: {what} lacks {', '.join(missing)}{hint}")


def _number(p: Path, table: dict[str, object], key: str, name: str) -> float:
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise OdokitInputError(f"{p}: `{name}` must be a finite number, got {v!r}")
    return float(v)


def write_robot(
    path: str | Path,
    robot: DiffDrive,
    noise: WheelNoise | SlipNoise | ErrorModel | None = None,
    *,
    force: bool = False,
    comment: str = "",
    inputs: Iterable[str | os.PathLike[str] | None] = (),
) -> Path:
    """Write a robot description; atomically, and with ``force`` replacing only an earlier
    robot file (:func:`odokit.io.outputs.check_output`, kind ``robot``).

    ``noise``: a WheelNoise, a SlipNoise or their sum (the ``[noise]`` table; the SlipNoise
    terms written when nonzero), or None for a file of the geometry only.
    """
    if noise is not None:
        wheels, slip = robot_noise(noise)  # checked before the output is
    p = check_output(path, kind="robot", force=force, inputs=inputs, name="robot file")
    lines = [
        "# odokit robot description" + (f": {comment}" if comment else ""),
        f"wheel_base = {robot.wheel_base!r}  # m",
        f"left_diameter = {robot.left_diameter!r}  # m",
        f"right_diameter = {robot.right_diameter!r}  # m",
        f"ticks_per_rev = {robot.ticks_per_rev!r}",
    ]
    if noise is not None:
        terms = {**wheels.parameters(), **slip.parameters()}
        lines += ["", "[noise]"] + [
            f"{k} = {v!r}  # {NOISE_UNITS[k]}"
            for k, v in terms.items()
            if k in WHEEL_NOISE_KEYS or v != 0.0
        ]
    with atomic_file(p) as fh:
        fh.write("\n".join(lines) + "\n")
    return p

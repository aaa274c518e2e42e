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

    [systematic]              # optional: the calibrated parameters' own uncertainty
    parameters = ["left_scale", "right_scale", "wheel_base"]
    cov = [[1e-7, 9e-8, 0.0], [9e-8, 1e-7, 0.0], [0.0, 0.0, 4e-7]]  # fractions, m
    between = [[9e-8, 8e-8, 0.0], [8e-8, 9e-8, 0.0], [0.0, 0.0, 3.5e-7]]  # optional
    sets = 15                 # optional: sets the between-set part came from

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

The ``[systematic]`` table is a
:class:`~odokit.core.systematic_uncertainty.SystematicUncertainty`: the parameters'
names (``left_scale``, ``right_scale`` fractions, ``wheel_base`` m, the conventions of
:mod:`odokit.core.systematic`), ``cov`` their total error covariance (calibration fit plus
between-set variation; one row per parameter, symmetric positive semi-definite) and,
optionally, ``between`` (its between-set part) and ``sets``. Its effect on the pose,
``S Sigma_p S^T``, is added to every covariance of :func:`odokit.dead_reckon` given it.
The geometry is in metres: a wheel more than 5 m across or a wheel base over 20 m is
refused as written in mm (:func:`odokit.core.plausibility.check_geometry`). The optional
``[limits]`` table bounds the robot's motion, :data:`LIMIT_KEYS` (defaults:
:class:`~odokit.core.plausibility.MotionLimits`); a log that exceeds them is refused.
A ``[calibration]`` table (written by ``odokit calibrate robot``) records what made the
file: the runs and days, the model, every parameter with its interval, the identifiability
decision and the cross-validated scores; :func:`read_robot` ignores it and
:func:`read_calibration` reads it.

Read with :func:`read_robot`, written by ``odokit calibrate ... --write-robot FILE``
(:func:`write_robot`, which never replaces a file unless told to).
"""

from __future__ import annotations

import json
import math
import os
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odokit.core.error_model import ErrorModel, SlipNoise, WheelNoise, robot_noise
from odokit.core.plausibility import DEFAULT_LIMITS, MotionLimits, check_geometry
from odokit.core.robot import DiffDrive
from odokit.core.systematic_uncertainty import SystematicUncertainty
from odokit.errors import OdokitInputError
from odokit.io._csv import open_regular
from odokit.io.outputs import ROBOT_HEADER, atomic_file, check_output

__all__ = [
    "RobotFile",
    "provenance_toml",
    "read_calibration",
    "read_robot",
    "read_toml",
    "write_robot",
]

# the table of a calibrated robot's provenance (written by ``odokit calibrate robot``): what
# runs, days and model made the file, every parameter with its interval, the identifiability
# decision and the cross-validated scores; read_robot accepts and ignores it
PROVENANCE_TABLE = "calibration"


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
SYSTEMATIC_KEYS = ("parameters", "cov", "between", "sets")
REQUIRED_SYSTEMATIC_KEYS = ("parameters", "cov")
MAX_BYTES = 1 << 20  # a robot file is a few hundred bytes: more is not one
# the [limits] table (optional, each key optional): MotionLimits' bounds, with their units
LIMIT_KEYS = {
    "wheel_speed": "m/s",
    "turn_rate": "rad/s",
    "wheel_acceleration": "m/s^2",
    "sample_interval": "s",
}
HOW_TO_GET_NOISE = (
    "calibrate the robot with `odokit calibrate robot --optiodom DIR ... -o FILE` (or add "
    "a [noise] table with k_left, k_right in m^1/2)"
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
    systematic: SystematicUncertainty | None = None  # the [systematic] table, if any
    limits: MotionLimits = DEFAULT_LIMITS


def read_robot(path: str | Path) -> RobotFile:
    """The robot description of a TOML file (module docstring).

    Raises :class:`~odokit.errors.OdokitInputError` naming the file for a file that
    cannot be read or is not UTF-8 TOML, a missing or unknown key (with the known keys),
    or a value that is not a number (``true`` is not 1).
    """
    p = Path(path)
    data = read_toml(p)
    data.pop(PROVENANCE_TABLE, None)  # what made the file: read_calibration reads it
    if "drive" in data:  # a drive of odokit.io.drive_file
        raise OdokitInputError(
            f"{p}: the robot file of a {_kind(data['drive'])} drive ([drive] table), where a "
            "differential drive's is needed (any drive's: odokit.io.drive_file.read_drive_robot;"
            " dead-reckon, simulate-drive, export ros2-control)"
        )
    known = (*GEOMETRY_KEYS, *OPTIONAL_GEOMETRY_KEYS, "noise", "systematic", "limits")
    _check_keys(p, data, known, GEOMETRY_KEYS, "robot file")
    geometry = {
        k: _number(p, data, k, k) for k in (*GEOMETRY_KEYS, *OPTIONAL_GEOMETRY_KEYS) if k in data
    }
    try:
        robot = check_geometry(DiffDrive(**geometry))
    except OdokitInputError as exc:
        raise type(exc)(f"{p}: {exc}") from exc
    systematic = _systematic(p, data["systematic"]) if "systematic" in data else None
    limits = _limits(p, data.get("limits", {}))
    if "noise" not in data:
        return RobotFile(robot, None, systematic, limits)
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
    return RobotFile(robot, wheels + slip if slip else wheels, systematic, limits)


def read_toml(path: str | Path) -> dict[str, object]:
    """The TOML of a robot file, as a table: an :class:`~odokit.errors.OdokitInputError`
    naming the file for a file that cannot be read, is larger than :data:`MAX_BYTES` or
    is not UTF-8 TOML."""
    p = Path(path)
    try:
        with open_regular(p, "robot file") as fh:
            raw = fh.read(MAX_BYTES + 1)
    except OSError as exc:
        raise OdokitInputError(f"{p}: cannot read the robot file: {exc.strerror}") from exc
    if len(raw) > MAX_BYTES:
        raise OdokitInputError(f"{p}: larger than {MAX_BYTES >> 10} KiB: not a robot file")
    try:
        return tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError:
        raise OdokitInputError(f"{p}: the robot file is not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise OdokitInputError(f"{p}: not valid TOML: {exc}") from exc


def _kind(table: object) -> str:
    kind = table.get("type") if isinstance(table, dict) else None
    return repr(kind) if isinstance(kind, str) else "non-differential"


def _systematic(p: Path, table: object) -> SystematicUncertainty:
    """The ``[systematic]`` table (module docstring), checked field by field."""
    if not isinstance(table, dict):
        raise OdokitInputError(f"{p}: `systematic` must be a table ([systematic]), got {table!r}")
    _check_keys(p, table, SYSTEMATIC_KEYS, REQUIRED_SYSTEMATIC_KEYS, "[systematic]")
    names = table["parameters"]
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise OdokitInputError(
            f"{p}: `systematic.parameters` must be a list of names, got {names!r}"
        )
    mats = {k: _matrix(p, table[k], len(names), k) for k in ("cov", "between") if k in table}
    sets = table.get("sets")
    if sets is not None and (isinstance(sets, bool) or not isinstance(sets, int)):
        raise OdokitInputError(f"{p}: `systematic.sets` must be a whole number, got {sets!r}")
    try:
        between = np.array(mats["between"]) if "between" in mats else np.zeros((0, 0))
        return SystematicUncertainty(tuple(names), np.array(mats["cov"]), between, sets)
    except OdokitInputError as exc:
        raise OdokitInputError(f"{p}: [systematic]: {exc}") from exc


def _matrix(p: Path, value: object, n: int, key: str) -> list[list[float]]:
    name = f"systematic.{key}"
    rows = value if isinstance(value, list) else None
    if rows is None or len(rows) != n or not all(isinstance(r, list) and len(r) == n for r in rows):
        raise OdokitInputError(
            f"{p}: `{name}` must be a {n} x {n} array of numbers (one row per parameter), "
            f"got {value!r}"
        )
    out = []
    for r in rows:
        for v in r:
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise OdokitInputError(f"{p}: `{name}` must hold finite numbers, got {v!r}")
        out.append([float(v) for v in r])
    return out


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
    systematic: SystematicUncertainty | None = None,
    calibration: Mapping[str, object] | None = None,
) -> Path:
    """Write a robot description; atomically, and with ``force`` replacing only an earlier
    robot file (:func:`odokit.io.outputs.check_output`, kind ``robot``).

    ``noise``: a WheelNoise, a SlipNoise or their sum (the ``[noise]`` table; the SlipNoise
    terms written when nonzero), or None for a file of the geometry only.
    ``systematic``: the ``[systematic]`` table (module docstring), or None for none.
    terms written when nonzero), or None for a file of the geometry only. ``calibration``:
    the provenance, written as the ``[calibration]`` table (:func:`provenance_toml`).
    """
    if noise is not None:
        wheels, slip = robot_noise(noise)  # checked before the output is
    if systematic is not None and not isinstance(systematic, SystematicUncertainty):
        raise OdokitInputError(
            "Expected `systematic` to be a SystematicUncertainty or None, got "
            f"{type(systematic).__name__}"
        )
    p = check_output(path, kind="robot", force=force, inputs=inputs, name="robot file")
    lines = [
        ROBOT_HEADER + (f": {comment}" if comment else ""),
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
    if systematic is not None:
        lines += [
            "",
            "[systematic]  # the calibrated parameters' error covariance (fractions, m)",
            "parameters = [" + ", ".join(f'"{n}"' for n in systematic.names) + "]",
            f"cov = {_toml_matrix(systematic.cov)}",
            f"between = {_toml_matrix(systematic.between)}",
        ]
        if systematic.sets is not None:
            lines.append(f"sets = {int(systematic.sets)}")
    if calibration is not None:
        lines += ["", *provenance_toml(calibration)]
    with atomic_file(p, force=force, kind="robot") as fh:
        fh.write("\n".join(lines) + "\n")
    return p


def _toml_matrix(m: object) -> str:
    rows = [[float(v) for v in r] for r in m]  # type: ignore[attr-defined]
    return "[" + ", ".join("[" + ", ".join(repr(v) for v in r) + "]" for r in rows) + "]"


# ------------------------------------------------------------- the [calibration] table
def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            repr(v)
            if math.isfinite(v)
            else ("nan" if math.isnan(v) else "inf" if v > 0 else "-inf")
        )
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string
    if isinstance(v, Mapping):
        inner = ", ".join(
            f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items() if x is not None
        )
        return "{ " + inner + " }" if inner else "{}"
    if isinstance(v, Iterable):
        return "[" + ", ".join(_toml_value(x) for x in v if x is not None) + "]"
    raise OdokitInputError(f"Expected a number, string, list or table in `calibration`, got {v!r}")


def _toml_key(k: object) -> str:
    key = str(k)
    return key if key and all(c.isalnum() or c in "_-" for c in key) else json.dumps(key)


def provenance_toml(table: Mapping[str, object], name: str = PROVENANCE_TABLE) -> list[str]:
    """``table`` as TOML lines under ``[name]``: values that are tables holding tables become
    sub-tables ``[name.key]``, other tables inline; None is left out (TOML has no null)."""
    head, subs = [f"[{name}]"], []
    for k, v in table.items():
        if v is None:
            continue
        if isinstance(v, Mapping) and any(isinstance(x, Mapping) for x in v.values()):
            subs += ["", *provenance_toml(v, f"{name}.{_toml_key(k)}")]
        else:
            head.append(f"{_toml_key(k)} = {_toml_value(v)}")
    return head + subs


def read_calibration(path: str | Path) -> dict[str, object] | None:
    """The ``[calibration]`` table of a robot file (what made it), or None without one;
    of any drive's robot file too (:mod:`odokit.io.drive_file`, whose drive is checked by
    its reader, not here)."""
    p = Path(path)
    if "drive" not in read_toml(p):  # any drive's file: read_drive_robot checks its drive
        read_robot(p)  # the file is a robot file
    table = tomllib.loads(p.read_bytes().decode("utf-8-sig")).get(PROVENANCE_TABLE)
    return dict(table) if isinstance(table, dict) else None

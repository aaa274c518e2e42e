"""Robot files of any drive (TOML): a ``[drive]`` table naming the kind, and ``[noise]``.

    # odokit robot description
    [drive]
    type = "crab"              # a kind of odokit.core.drives.drive_types()
    # Radius of the driving wheel, m (> 0).
    wheel_radius = 0.05
    ...

    [noise]                    # the fields of noise_types()["crab"]
    k_angle = 0.02

The ``[drive]`` table holds ``type`` (the drive's :attr:`~odokit.core.drives.base.Drive.kind`)
and the drive dataclass's fields, by name, in SI units (what its docstring says: m, rad);
``[noise]`` the fields of the kind's noise dataclass (:func:`odokit.core.drives.noise_types`).
A field without a default must be given; one the dataclass does not have, an unknown
``type``, a missing field or a value of the wrong kind is an error of one line naming the
file, the field and the fields (or kinds) known. The values are checked by the dataclasses
themselves (their errors prefixed with the file), then for plausibility
(:func:`check_lengths`): a field that the class's docstring documents in metres (its
``Parameters`` entry gives the unit ``m``) is refused beyond :data:`MAX_LENGTH` (a length
written in mm) and, when documented ``> 0`` (a size: a diameter, a wheel base), below
:data:`MIN_SIZE`. A field documented otherwise is not bounded here. A file without
``[noise]`` describes the drive only (the commands that compute a covariance refuse it
unless ``--no-noise``). ``[calibration]`` (what made the file) is accepted and ignored.

The differential drive keeps its own format (:mod:`odokit.io.robot_file`: its geometry at
the top level, ``[noise]`` with its slip terms, ``[systematic]``, ``[limits]``):
:func:`read_drive_robot` reads such a file through :func:`~odokit.io.robot_file.read_robot`
and :func:`write_drive_robot` writes a :class:`~odokit.core.robot.DiffDrive` through
:func:`~odokit.io.robot_file.write_robot`, so that one reader serves every drive and the
differential drive's files and results stay as they were. A ``[drive]`` table of type
``differential`` is refused, pointing at that format (one format per drive).

Neither the drives nor their noises are named here: only the registry
(:mod:`odokit.core.drives.registry`) and the dataclasses' fields and docstrings.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from odokit.core.drives import registry
from odokit.core.drives.base import Drive, DriveNoise
from odokit.errors import ImplausibleInputError, OdokitInputError
from odokit.io.outputs import ROBOT_HEADER, atomic_file, check_output
from odokit.io.robot_file import (
    PROVENANCE_TABLE,
    RobotFile,
    provenance_toml,
    read_robot,
    read_toml,
    write_robot,
)

__all__ = [
    "DIFFERENTIAL",
    "MAX_LENGTH",
    "MIN_SIZE",
    "DriveFile",
    "check_lengths",
    "field_docs",
    "read_drive_robot",
    "write_drive_robot",
]

DIFFERENTIAL = "differential"  # the kind whose robot file is odokit.io.robot_file's
MAX_LENGTH = 20.0  # m: a length beyond it is one written in mm (the wheel base bound)
MIN_SIZE = 1e-3  # m: no wheel, track or wheel base of a wheeled robot is smaller
_ENTRY = re.compile(r"^(\w+(?:\s*,\s*\w+)*)\s*:")  # "name : type" or "a, b : float"
_METRES = re.compile(r"(?<![\w/^*])m(?![\w/^*])")  # the unit m, not m/s, m^1/2, rad/m


@dataclass(frozen=True)
class DriveFile:
    """A robot file's drive and noise (None without ``[noise]``), and, for a differential
    drive's file, all it holds (``differential``: its [systematic], [limits], ...)."""

    drive: Drive
    noise: DriveNoise | None
    differential: RobotFile | None = None

    @property
    def kind(self) -> str:
        return self.drive.kind


def field_docs(cls: type) -> dict[str, str]:
    """Each field's description in the numpydoc ``Parameters`` section of ``cls``'s
    docstring, one line (``{}`` when it has none)."""
    lines = [*(cls.__doc__ or "").splitlines(), ""]
    rule = [bool(t.strip()) and set(t.strip()) == {"-"} for t in lines]
    out: dict[str, list[str]] = {}
    names: list[str] = []
    inside, indent = False, ""
    for i, line in enumerate(lines[:-1]):
        text = line.strip()
        if not inside:
            inside = text == "Parameters" and rule[i + 1]
            indent = line[: len(line) - len(line.lstrip())] if inside else ""
            continue
        if rule[i]:
            continue
        if text and rule[i + 1]:  # the next section's title
            break
        at_title = line.startswith(indent) and not line[len(indent) :].startswith(" ")
        m = _ENTRY.match(text) if at_title else None
        if m:
            names = [n.strip() for n in m.group(1).split(",")]
            for n in names:
                out[n] = []
        elif text:
            for n in names:
                out[n].append(text)
    return {k: " ".join(v) for k, v in out.items()}


def check_lengths(obj: Drive) -> Drive:
    """``obj`` if every field its docstring documents in metres is at most
    :data:`MAX_LENGTH` in size and, documented ``> 0``, at least :data:`MIN_SIZE`; else an
    :class:`~odokit.errors.ImplausibleInputError` naming the field and the likely mistake."""
    for name, doc in field_docs(type(obj)).items():
        value = getattr(obj, name, None)
        if not _METRES.search(doc) or isinstance(value, bool) or not isinstance(value, int | float):
            continue
        size = abs(float(value))
        if size > MAX_LENGTH:
            detail = f"`{name}` = {value:g} m, more than {MAX_LENGTH:g} m"
            hint = f"written in mm? give metres ({value / 1000:g})"
        elif "> 0" in doc and size < MIN_SIZE:
            detail = f"`{name}` = {value:g} m, less than {MIN_SIZE * 1000:g} mm"
            hint = "no wheeled robot's is that small: give metres"
        else:
            continue
        raise ImplausibleInputError(f"{detail}: {hint}", None, name, detail, float(value))
    return obj


def read_drive_robot(path: str | Path) -> DriveFile:
    """The drive and noise of a robot file of any drive (module docstring)."""
    p = Path(path)
    data = read_toml(p)
    if "drive" not in data:  # the differential drive's own format
        rf = read_robot(p)
        return DriveFile(rf.robot, rf.noise, rf)
    data.pop(PROVENANCE_TABLE, None)
    _known(p, data, ("drive", "noise"), "the robot file of a drive")
    table = _table(p, data["drive"], "drive")
    kinds = registry.drive_types()
    kind = table.get("type")
    if not isinstance(kind, str) or kind not in kinds:
        raise OdokitInputError(
            f"{p}: `drive.type` must be the kind of a drive, one of "
            f"{', '.join(sorted(kinds))}, got {kind!r}"
        )
    if kind == DIFFERENTIAL:
        raise OdokitInputError(
            f"{p}: a differential drive's robot file has its geometry at the top level "
            "(wheel_base = ..., left_diameter, right_diameter, ticks_per_rev; docs/cli.md), "
            "not in a [drive] table"
        )
    fields = {k: v for k, v in table.items() if k != "type"}
    drive = _build(p, kinds[kind], fields, "drive", ("type",))
    try:
        check_lengths(drive)
    except OdokitInputError as exc:
        raise type(exc)(f"{p}: [drive]: {exc}") from None
    if "noise" not in data:
        return DriveFile(drive, None)
    noise_cls = registry.noise_types().get(kind)
    if noise_cls is None:
        raise OdokitInputError(f"{p}: a {kind} drive has no noise model (noise_types())")
    noise = _build(p, noise_cls, _table(p, data["noise"], "noise"), "noise", ())
    return DriveFile(drive, noise)


def _table(p: Path, value: object, name: str) -> dict[str, object]:
    if not isinstance(value, dict):
        raise OdokitInputError(f"{p}: `{name}` must be a table ([{name}]), got {value!r}")
    return value


def _known(p: Path, table: Mapping[str, object], known: tuple[str, ...], what: str) -> None:
    unknown = [k for k in table if k not in known]
    if unknown:
        raise OdokitInputError(
            f"{p}: unknown key(s) {', '.join(map(repr, unknown))} in {what} "
            f"(known: {', '.join(known) or 'none'})"
        )


def _build(
    p: Path, cls: type[Any], table: dict[str, object], name: str, extra: tuple[str, ...]
) -> Any:
    """An instance of the dataclass ``cls`` from the TOML table ``[name]``, checked."""
    if not dataclasses.is_dataclass(cls):
        raise OdokitInputError(f"{p}: {cls.__name__} is not a dataclass: cannot read [{name}]")
    fields = [f for f in dataclasses.fields(cls) if f.init]
    known = tuple(f.name for f in fields)
    _known(p, table, (*extra, *known), f"[{name}] of {cls.__name__}")
    need = [
        f.name
        for f in fields
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    missing = [k for k in need if k not in table]
    if missing:
        raise OdokitInputError(
            f"{p}: [{name}] lacks {', '.join(missing)} (fields of {cls.__name__}: "
            f"{', '.join(known)})"
        )
    values = {f.name: _value(p, f, table[f.name], name) for f in fields if f.name in table}
    try:
        return cls(**values)
    except OdokitInputError as exc:
        raise type(exc)(f"{p}: [{name}]: {exc}") from None


def _value(p: Path, f: dataclasses.Field[Any], v: object, table: str) -> object:
    """A TOML value as the field takes it: numbers (finite; ``true`` is not 1) as floats,
    whole numbers kept for an ``int`` field, booleans, strings and lists of numbers (as a
    tuple of floats) where so annotated."""
    ann = str(f.type)
    if isinstance(v, bool):
        if ann == "bool":
            return v
    elif isinstance(v, str):
        if "str" in ann:
            return v
    elif ann == "int":
        if isinstance(v, int):
            return v
    elif isinstance(v, int | float) and math.isfinite(v):
        return float(v)
    elif isinstance(v, list) and "tuple" in ann and all(_finite(x) for x in v):
        return tuple(float(x) for x in v)
    what = {"bool": "true or false", "int": "a whole number"}.get(ann, "a finite number")
    what += " (or a list of them)" if "tuple" in ann else ""
    raise OdokitInputError(f"{p}: `{table}.{f.name}` must be {what}, got {v!r}")


def _finite(x: object) -> bool:
    return not isinstance(x, bool) and isinstance(x, int | float) and math.isfinite(x)


def write_drive_robot(
    path: str | Path,
    drive: Drive,
    noise: DriveNoise | None = None,
    *,
    force: bool = False,
    comment: str = "",
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    calibration: Mapping[str, object] | None = None,
) -> Path:
    """Write the robot file of ``drive`` and ``noise`` (module docstring; None: no
    ``[noise]``), each field with its docstring's description as a comment; atomically,
    ``force`` replacing only an earlier robot file. A differential drive's is written by
    :func:`~odokit.io.robot_file.write_robot`."""
    if not isinstance(drive, Drive):
        raise OdokitInputError(f"Expected `drive` to be a Drive, got {type(drive).__name__}")
    if drive.kind == DIFFERENTIAL:
        return write_robot(
            path, drive, noise, force=force, comment=comment, inputs=inputs,  # type: ignore[arg-type]
            calibration=calibration,
        )  # fmt: skip
    want = registry.noise_types().get(drive.kind)
    if noise is not None and (want is None or not isinstance(noise, want)):
        raise OdokitInputError(
            f"Expected `noise` to be a {getattr(want, '__name__', 'noise of the drive')} "
            f"for a {drive.kind} drive, or None, got {type(noise).__name__}"
        )
    p = check_output(path, kind="robot", force=force, inputs=inputs, name="robot file")
    lines = [ROBOT_HEADER + (f": {comment}" if comment else "")]
    lines += ["", "[drive]", f"type = {json.dumps(drive.kind)}", *_fields(drive)]
    if noise is not None:
        lines += ["", "[noise]", *_fields(noise)]
    if calibration is not None:
        lines += ["", *provenance_toml(calibration)]
    with atomic_file(p, force=force, kind="robot") as fh:
        fh.write("\n".join(lines) + "\n")
    return p


def _fields(obj: object) -> list[str]:
    docs = field_docs(type(obj))
    out = []
    for f in dataclasses.fields(obj):  # type: ignore[arg-type]
        v = getattr(obj, f.name)
        if not f.init or v is None:  # TOML has no null: a None field keeps its default
            continue
        if f.name in docs:
            out.append(f"# {docs[f.name]}")
        out.append(f"{f.name} = {_toml(v)}")
    return out


def _toml(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    raise OdokitInputError(
        f"cannot write {v!r} in a robot file: a number, boolean, string or tuple of numbers"
    )

"""Robot description files (TOML).

    # odokit robot description
    wheel_base = 0.2          # m
    left_diameter = 0.084     # m
    right_diameter = 0.084    # m
    ticks_per_rev = 2796.8    # encoder ticks per wheel revolution

    [noise]
    k_left = 0.001            # m^1/2 (Chong & Kleeman eq. 4)
    k_right = 0.001

Read with :func:`read_robot`, written by ``odokit calibrate ... --write-robot FILE``
(:func:`write_robot`, which never replaces a file unless told to).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from odokit.core.error_model import WheelNoise
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

__all__ = ["RobotFile", "read_robot", "write_robot"]


@dataclass(frozen=True)
class RobotFile:
    robot: DiffDrive
    noise: WheelNoise


def read_robot(path: str | Path) -> RobotFile:
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except OSError as exc:
        raise OdokitInputError(f"{p}: cannot read the robot file: {exc.strerror}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise OdokitInputError(f"{p}: not valid TOML: {exc}") from exc
    need = ("wheel_base", "left_diameter", "right_diameter", "ticks_per_rev")
    missing = [k for k in need if k not in data]
    if missing:
        raise OdokitInputError(f"{p}: robot file lacks {', '.join(missing)}")
    vals = {}
    for k in need:
        v = data[k]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise OdokitInputError(f"{p}: `{k}` must be a number, got {v!r}")
        vals[k] = float(v)
    noise = data.get("noise", {})
    if not isinstance(noise, dict):
        raise OdokitInputError(f"{p}: [noise] must be a table")
    try:
        robot = DiffDrive(**vals)
        wn = WheelNoise(float(noise.get("k_left", 0.0)), float(noise.get("k_right", 0.0)))
    except (OdokitInputError, TypeError, ValueError) as exc:
        raise OdokitInputError(f"{p}: {exc}") from exc
    return RobotFile(robot, wn)


def write_robot(
    path: str | Path,
    robot: DiffDrive,
    noise: WheelNoise | None = None,
    *,
    force: bool = False,
    comment: str = "",
) -> Path:
    p = Path(path)
    if p.exists() and not force:
        raise OdokitInputError(f"{p} exists; pass --force to overwrite it")
    lines = [
        "# odokit robot description" + (f": {comment}" if comment else ""),
        f"wheel_base = {robot.wheel_base!r}  # m",
        f"left_diameter = {robot.left_diameter!r}  # m",
        f"right_diameter = {robot.right_diameter!r}  # m",
        f"ticks_per_rev = {robot.ticks_per_rev!r}",
    ]
    if noise is not None:
        lines += [
            "",
            "[noise]",
            f"k_left = {noise.k_left!r}  # m^1/2",
            f"k_right = {noise.k_right!r}  # m^1/2",
        ]
    p.write_text("\n".join(lines) + "\n")
    return p

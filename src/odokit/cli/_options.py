"""Shared options of the odokit commands: parent parsers, argument types and helpers.

Every command module (:mod:`odokit.cli.predict`, ...) builds its parser from the parent
parsers of :class:`Parents` (the same flag for the same thing in every command) and
imports the argument types below. Nothing heavy is imported here, so ``--help`` is fast.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING, NamedTuple, TypeAlias

# defined in odokit.cli, where ``odokit --help`` finds them without importing this module
from odokit.cli import CliError as CliError
from odokit.cli import Parser as Parser
from odokit.cli._inputs import add_no_noise, fill_noise

if TYPE_CHECKING:  # json, pathlib, dataclasses: kept off --help's path
    from pathlib import Path

    import numpy as np

    from odokit.core.error_model import ErrorModel
    from odokit.core.trajectory import Trajectory

Subparsers: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"


# ----------------------------------------------------------------- argument types
def _floats(text: str, n: int | None, what: str) -> list[float]:
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected {what}, comma-separated numbers, got {text!r}"
        ) from None
    if n is not None and len(vals) != n:
        raise argparse.ArgumentTypeError(f"expected {what} ({n} numbers), got {text!r}")
    if not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected finite numbers for {what}, got {text!r}")
    return vals


def move(text: str) -> list[float]:
    """``L,R``: one move's left and right wheel distances, m."""
    return _floats(text, 2, "a move L,R (left and right wheel distances in m)")


def pose(text: str) -> list[float]:
    """``x,y,theta``."""
    return _floats(text, 3, "a pose x,y,theta")


def _diag(text: str) -> list[float]:
    return _floats(text, 3, "three variances vx,vy,vtheta")


def _cov9(text: str) -> list[float]:
    return _floats(text, 9, "a 3 x 3 covariance c11,c12,...,c33 in row-major order")


def count(text: str) -> int:
    """A whole number >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return v


def seed(text: str) -> int:
    """An integer seed >= 0."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer seed >= 0, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer seed >= 0, got {text!r}")
    return v


def finite(text: str) -> float:
    """A finite number."""
    return _floats(text, 1, "a number")[0]


def num(v: object) -> float:
    """A number of a result dictionary, as a float."""
    if not isinstance(v, int | float):  # pragma: no cover - internal results are numbers
        raise CliError(f"expected a number, got {v!r}")
    return float(v)


# ----------------------------------------------------------------- parent parsers
def _parent() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(add_help=False)


def _add_move(p: argparse.ArgumentParser, required: bool) -> None:
    p.add_argument(
        "--move",
        type=move,
        action="append",
        required=required,
        default=None,
        metavar="L,R",
        help="one constant-curvature segment: left and right wheel distances, m "
        "(negative backward); repeat for a path",
    )


def _add_pose0(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--pose0",
        type=pose,
        default=[0.0, 0.0, 0.0],
        metavar="x,y,theta",
        help="initial pose: x, y in m, theta in rad",
    )


def add_cov0(p: argparse.ArgumentParser) -> None:
    """``--cov0-diag`` or ``--cov0`` (read by :func:`cov0_matrix`), for a command whose
    parents do not include ``motion`` (``filter``)."""
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--cov0-diag", type=_diag, metavar="vx,vy,vtheta", help="initial variances: m^2, m^2, rad^2"
    )
    g.add_argument(
        "--cov0",
        type=_cov9,
        metavar="c11,...,c33",
        help="initial 3 x 3 covariance of x (m), y (m), theta (rad), row-major: m^2, m rad, rad^2",
    )


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="overwrite existing output files")


class Parents(NamedTuple):
    """The parent parsers that commands share (pass them to ``parents=[...]``)."""

    robot: argparse.ArgumentParser  # --robot FILE (optional), --wheel-base B
    noise: argparse.ArgumentParser  # --k-left K, --k-right K, --no-noise
    robot_file: argparse.ArgumentParser  # --robot FILE (required), --no-noise
    motion: argparse.ArgumentParser  # --move (required), --pose0, --cov0-diag | --cov0
    path: argparse.ArgumentParser  # --move (required), --pose0
    pose0: argparse.ArgumentParser  # --pose0
    output: argparse.ArgumentParser  # -o/--output OUT (required), --force
    force: argparse.ArgumentParser  # --force
    json: argparse.ArgumentParser  # --json
    progress: argparse.ArgumentParser  # --progress / --no-progress


def build_parents() -> Parents:
    """The shared parent parsers, built once per :func:`odokit.cli.build_parser`."""
    robot, noise, robot_file = _parent(), _parent(), _parent()
    robot.add_argument(
        "--robot",
        metavar="FILE",
        default=None,
        help="robot TOML: geometry and noise constants (flags given beside it win)",
    )
    robot.add_argument("--wheel-base", type=finite, metavar="B", help="wheel base, m")
    noise.add_argument("--k-left", type=finite, metavar="K", help="left wheel noise k_L, m^1/2")
    noise.add_argument("--k-right", type=finite, metavar="K", help="right wheel noise k_R, m^1/2")
    robot_file.add_argument("--robot", required=True, metavar="FILE", help="robot TOML")
    add_no_noise(noise)
    add_no_noise(robot_file)
    motion, path, pose0 = _parent(), _parent(), _parent()
    for p in (motion, path):
        _add_move(p, required=True)
        _add_pose0(p)
    add_cov0(motion)
    _add_pose0(pose0)
    force, js, progress = _parent(), _parent(), _parent()
    _add_force(force)
    js.add_argument("--json", action="store_true", help="print one JSON object")
    progress.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="progress bar on stderr (default: when stderr is a terminal)",
    )
    return Parents(
        robot, noise, robot_file, motion, path, pose0, output_options(), force, js, progress
    )


def output_options(
    *,
    required: bool = True,
    default: str | None = None,
    metavar: str = "OUT",
    help: str = "output file",
    old_out: bool = False,
) -> argparse.ArgumentParser:
    """A parent parser with ``-o/--output`` and ``--force``; ``old_out`` keeps the spelling
    ``--out`` of odokit 0.1 working, hidden from the help (it goes in 0.3)."""
    p = _parent()
    p.add_argument("-o", "--output", required=required, default=default, metavar=metavar, help=help)
    if old_out:
        p.add_argument("--out", dest="output", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    _add_force(p)
    return p


def kelly_options(heading: bool = True) -> argparse.ArgumentParser:
    """Kelly's error sources (``--encoder-alpha``, ``--gyro-density``, ...) and ``--speed``."""
    p = _parent()
    k = p.add_argument_group("Kelly error sources (--model kelly)")
    if heading:
        k.add_argument(
            "--heading",
            choices=["integrated", "direct"],
            default=None,
            help="integrated (default; gyro or wheels) or direct (compass)",
        )
    k.add_argument(
        "--encoder-alpha",
        type=finite,
        default=0.0,
        metavar="A",
        help="distance noise sigma_vv = A |V|, A in m",
    )
    k.add_argument(
        "--gyro-density",
        type=finite,
        default=0.0,
        metavar="G",
        help="gyro rate-noise density, rad^2/s (integrated heading)",
    )
    if heading:
        k.add_argument(
            "--compass-density",
            type=finite,
            default=0.0,
            metavar="C",
            help="compass error spectral density, rad^2 s (direct heading)",
        )
    k.add_argument(
        "--speed",
        type=finite,
        default=None,
        metavar="V",
        help="constant speed, m/s: turns path length into time",
    )
    return p


def add_command(
    subparsers: Subparsers,
    name: str,
    *,
    help: str,
    description: str,
    epilog: str,
    parents: list[argparse.ArgumentParser],
) -> argparse.ArgumentParser:
    """One command's parser, with its description and example laid out as written."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        name,
        help=help,
        description=description,
        epilog=epilog,
        parents=parents,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return p


# ----------------------------------------------------------------- helpers of the commands
def apply_robot_file(args: argparse.Namespace, *, needs_noise: bool = True) -> None:
    """Fill the robot flags not given (``--wheel-base``, calibrate's nominal parameters)
    from ``--robot FILE``, and the noise flags by :func:`odokit.cli._inputs.fill_noise`
    (a file without ``[noise]`` refused unless ``--no-noise`` or not ``needs_noise``)."""
    rf = None
    if args.robot is not None:
        from odokit.io.robot_file import read_robot

        rf = read_robot(args.robot)
        for k in ("wheel_base", "left_diameter", "right_diameter", "ticks_per_rev"):
            if hasattr(args, k) and getattr(args, k) is None:
                setattr(args, k, getattr(rf.robot, k))
    fill_noise(args, rf, needs_noise)


def require_wheel_base(args: argparse.Namespace, command: str) -> None:
    """:func:`apply_robot_file`, then insist on a wheel base."""
    apply_robot_file(args)
    if args.wheel_base is None:
        raise CliError(f"odokit {command}: give --wheel-base B or --robot FILE")


def refuse_overwrite(
    path: str | Path,
    force: bool,
    *,
    kind: str | None = None,
    inputs: tuple[str | Path | None, ...] = (),
) -> Path:
    """``path`` as a Path, checked before the work by :func:`odokit.io.outputs.check_output`
    when ``kind`` is given (folder exists, not one of ``inputs``, ``force`` replaces only an
    earlier output of that kind); without ``kind``, only: refused if it exists and
    ``force`` is not set."""
    if kind is not None:
        from odokit.io.outputs import check_output

        return check_output(path, kind=kind, force=force, inputs=inputs)
    from pathlib import Path

    p = Path(path)
    if p.exists() and not force:
        raise CliError(f"{p} exists; pass --force to overwrite it")
    return p


def show_progress(args: argparse.Namespace) -> bool:
    """``--progress`` / ``--no-progress``, else whether stderr is a terminal."""
    return sys.stderr.isatty() if args.progress is None else bool(args.progress)


def cov0_matrix(args: argparse.Namespace) -> np.ndarray | None:
    """The initial covariance of ``--cov0-diag`` or ``--cov0``, else None."""
    import numpy as np

    if args.cov0_diag is not None:
        return np.diag(args.cov0_diag)
    if args.cov0 is not None:
        return np.array(args.cov0).reshape(3, 3)
    return None


def summary(pose: np.ndarray, cov: np.ndarray, model: str) -> str:
    """The mean, standard deviations and correlations, as the paper prints them."""
    import numpy as np

    std = np.sqrt(np.maximum(np.diag(cov), 0.0))

    def corr(i: int, j: int) -> str:
        if std[i] == 0.0 or std[j] == 0.0:
            return "n/a"
        return f"{100.0 * cov[i, j] / (std[i] * std[j]):.3f}"

    wrapped = pose[2] % (2 * math.pi)
    return "\n".join(
        [
            f"model: {model}",
            f"mean x (m)          {pose[0]: .6g}",
            f"mean y (m)          {pose[1]: .6g}",
            f"mean theta (rad)    {pose[2]: .6g}   ({wrapped:.6g} mod 2 pi)",
            f"stddev x (m)        {std[0]: .5g}",
            f"stddev y (m)        {std[1]: .5g}",
            f"stddev theta (rad)  {std[2]: .5g}",
            f"corr x-theta (%)    {corr(0, 2)}",
            f"corr y-theta (%)    {corr(1, 2)}",
            f"corr x-y (%)        {corr(0, 1)}",
        ]
    )


def print_prediction(args: argparse.Namespace, pose: np.ndarray, cov: np.ndarray) -> None:
    """One JSON object with ``--json``, else :func:`summary`."""
    import json

    if args.json:
        print(json.dumps({"pose": pose.tolist(), "cov": cov.tolist(), "model": args.model}))
    else:
        print(summary(pose, cov, args.model))


def kelly_model(args: argparse.Namespace) -> ErrorModel:
    """The error model of the wheel-noise and Kelly-source flags."""
    from odokit.core.error_model import ErrorModel, ErrorSource, WheelNoise
    from odokit.core.kelly.sources import EncoderNoise, GyroNoise

    sources: list[ErrorSource] = []
    if args.k_left or args.k_right:
        sources.append(WheelNoise(args.k_left, args.k_right))
    if args.encoder_alpha:
        sources.append(EncoderNoise(args.encoder_alpha))
    if args.gyro_density:
        sources.append(GyroNoise(args.gyro_density))
    return ErrorModel(tuple(sources))


def kelly_trajectory(args: argparse.Namespace) -> Trajectory:
    """The trajectory of ``--move``, ``--pose0``, ``--wheel-base`` and ``--speed``;
    time-based sources (gyro, compass, gyro bias) need ``--speed``."""
    import numpy as np

    from odokit.core.trajectory import Trajectory

    moves = np.array(args.move)
    timed = (
        getattr(args, "gyro_density", 0.0)
        or getattr(args, "compass_density", 0.0)
        or getattr(args, "gyro_bias", 0.0)
    )
    if timed and args.speed is None:
        raise CliError("time-based sources (gyro, compass) need --speed V (m/s)")
    return Trajectory.from_wheels(
        moves[:, 0], moves[:, 1], args.wheel_base, args.pose0, speed=args.speed
    )

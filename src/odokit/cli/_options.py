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
from odokit.cli._inputs import add_counter_bits, add_no_noise, fill_noise

if TYPE_CHECKING:  # json, pathlib, dataclasses: kept off --help's path
    from pathlib import Path

    from odokit.io.logs import LogColumns

Subparsers: TypeAlias = "argparse._SubParsersAction[argparse.ArgumentParser]"

# as odokit.io.logs and odokit.calibration.runs (they need numpy); the tests hold them equal
MAX_CHUNK_ROWS, SIGMA_RANGE = 10**7, (1e-6, 1e3)  # SIGMA_RANGE: a micrometre to a km


def _q(text: str) -> str:  # odokit.core.checks.quoted, without numpy
    return r if len(r := repr(text)) <= 40 else r[:37] + "..."


# ----------------------------------------------------------------- argument types
def _floats(text: str, n: int | None, what: str) -> list[float]:
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected {what}, comma-separated numbers, got {_q(text)}"
        ) from None
    if n is not None and len(vals) != n:
        raise argparse.ArgumentTypeError(f"expected {what} ({n} numbers), got {_q(text)}")
    if not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected finite numbers for {what}, got {_q(text)}")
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


def sigmas(text: str) -> tuple[float, float, float]:
    """``SX,SY,STHETA``: three standard deviations (m, m, rad), each in SIGMA_RANGE."""
    try:
        vals = _floats(text, 3, "three standard deviations SX,SY,STHETA")
    except argparse.ArgumentTypeError:
        vals = []
    if len(vals) != 3 or not all(SIGMA_RANGE[0] <= v <= SIGMA_RANGE[1] for v in vals):
        raise argparse.ArgumentTypeError(
            "expected three standard deviations SX,SY,STHETA (m, m, rad), each in "
            f"{SIGMA_RANGE[0]:g}..{SIGMA_RANGE[1]:g}, got {_q(text)}"
        )
    return vals[0], vals[1], vals[2]


def add_gt_sigma(p: argparse.ArgumentParser) -> None:
    """``--gt-sigma SX,SY,STHETA``: the ground truth's own error (filter, validate)."""
    p.add_argument(
        "--gt-sigma",
        type=sigmas,
        default=None,
        metavar="SX,SY,STHETA",
        help="standard deviations of the ground truth's own error, x, y in m and theta in "
        "rad, each in 1e-6..1e3, added to the predicted covariance where the ground truth "
        "scores it (default the motion capture's of odokit.core.stats.GROUND_TRUTH_SIGMA, "
        "1e-3,1e-3,2e-3)",
    )


def count(text: str) -> int:
    """A whole number >= 1."""
    try:
        v = int(text)
    except ValueError:  # not a whole number, or too many digits for int()
        v = 0
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {_q(text)}")
    return v


def chunk_rows(text: str) -> int:
    """Rows read at a time: a whole number in 1..MAX_CHUNK_ROWS (10**7, about 320 MB)."""
    if (v := count(text)) > MAX_CHUNK_ROWS:
        raise argparse.ArgumentTypeError(f"expected at most {MAX_CHUNK_ROWS}, got {_q(text)}")
    return v


def runs(text: str) -> int:
    """A number of Monte Carlo runs >= 2: one run has no sample covariance (it would be 0)."""
    v = count(text)
    if v < 2:
        raise argparse.ArgumentTypeError(
            f"expected at least 2 runs (a covariance needs two), got {_q(text)}"
        )
    return v


def seed(text: str) -> int:
    """An integer seed >= 0."""
    try:
        v = int(text)
    except ValueError:  # not a whole number, or too many digits for int()
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer seed >= 0, got {_q(text)}")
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
    robot_only: argparse.ArgumentParser  # --robot FILE (required), for what ignores [noise]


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
    robot_only = _parent()
    for p in (robot_file, robot_only):
        p.add_argument("--robot", required=True, metavar="FILE", help="robot TOML")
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
    out = output_options()
    return Parents(
        robot, noise, robot_file, motion, path, pose0, out, force, js, progress, robot_only
    )


def log_options() -> argparse.ArgumentParser:
    """How an encoder log is read, the same in every command that reads one (dead-reckon,
    filter, plot path|covariance): :class:`odokit.io.logs.LogColumns` and the chunk size."""
    p = _parent()
    g = p.add_argument_group("the encoder log's columns (odokit.io.logs.read_wheel_log)")
    g.add_argument("--time-column", default="t", help="column of the times (default t)")
    g.add_argument("--time-unit", choices=["s", "ms", "us", "ns"], default="s", help="(default s)")
    for side in ("left", "right"):
        g.add_argument(f"--{side}-column", help=f"default ticks_{side}, or d_{side}")
    g.add_argument("--distances", action="store_true", help="the wheel columns are metres")
    g.add_argument(
        "--cumulative",
        action="store_true",
        help="the wheel columns are counts (or distances) since the start, not increments",
    )
    add_counter_bits(g)
    g.add_argument(
        "--chunk-rows",
        type=chunk_rows,
        default=100_000,
        metavar="N",
        help=f"rows read at a time, 1..{MAX_CHUNK_ROWS} (default 100000)",
    )
    return p


def log_columns(args: argparse.Namespace) -> LogColumns:
    """The :class:`~odokit.io.logs.LogColumns` of :func:`log_options`' flags."""
    from odokit.io.logs import LogColumns

    return LogColumns(
        args.time_column,
        args.left_column or "",
        args.right_column or "",
        args.distances,
        args.cumulative,
        args.counter_bits,
        args.time_unit,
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

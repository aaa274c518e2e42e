"""What the commands read: the robot's error model (``--no-noise``) and log counters
(``--counter-bits``); and the progress bar of the long commands (:class:`Progress`).

A robot file without a ``[noise]`` table (what ``calibrate umbmark`` and ``calibrate
trajectory --write-robot`` write) holds no error model: a command that computes a
covariance from it refuses it, saying how to get one, unless ``--no-noise`` says that a
covariance without wheel noise is what is wanted. A robot's error model is its wheel noise
plus, optionally, a :class:`~odokit.core.error_model.SlipNoise` (the ``[noise]`` keys
``along``, ``turn_along``, ``turn_heading``): :func:`robot_and_noise` returns both, and
:func:`fill_noise` puts the file's SlipNoise in ``args.slip`` beside the ``--k-left``,
``--k-right`` flags, for the commands to pass on (:func:`flag_noise`) or refuse
(:func:`refuse_slip`) where the model they compute cannot carry it. Errors here are
:class:`~odokit.errors.OdokitInputError` (one line, exit status 2); this module imports
nothing of :mod:`odokit.cli._options`, which builds its parent parsers with it.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any, TextIO

from odokit.errors import OdokitInputError

if TYPE_CHECKING:
    from collections.abc import Callable

    from odokit.core.error_model import ErrorModel, SlipNoise, WheelNoise
    from odokit.core.robot import DiffDrive
    from odokit.io.optiodom import RunSources
    from odokit.io.robot_file import RobotFile

__all__ = [
    "Progress",
    "add_counter_bits",
    "add_no_noise",
    "fill_noise",
    "flag_noise",
    "refuse_slip",
    "robot_and_noise",
    "run_sources_of",
]

NOISE_FLAGS = ("k_left", "k_right")


def add_no_noise(p: argparse.ArgumentParser) -> None:
    """``--no-noise``: compute without wheel noise (the robot file's ``[noise]`` not needed)."""
    p.add_argument(
        "--no-noise",
        action="store_true",
        help="no wheel noise: the covariance only carries the initial one (needed to use a "
        "robot file without [noise]; ignores its [noise])",
    )


def counter_bits(text: str) -> int:
    """A counter width, 2..64 bits."""
    try:
        v = int(text)
    except ValueError:
        v = 0
    if not 2 <= v <= 64:
        raise argparse.ArgumentTypeError(f"expected a counter width in bits, 2..64, got {text!r}")
    return v


def add_counter_bits(p: argparse._ActionsContainer) -> None:
    """``--counter-bits N`` for logs of cumulative counts (with ``--cumulative``)."""
    p.add_argument(
        "--counter-bits",
        type=counter_bits,
        default=None,
        metavar="N",
        help="with --cumulative: the encoder counters are N-bit and wrap around (signed or "
        "unsigned readings); without it a jump of more than 32768 ticks is an error "
        "(give 64 for counts that never wrap)",
    )


def _refusal(robot: str, command: str, flags: bool) -> OdokitInputError:
    alt = "give --k-left K --k-right K, or " if flags else ""
    return OdokitInputError(
        f"{robot}: the robot file has no [noise] table, so odokit {command} cannot compute "
        "the covariance: calibrate the robot with `odokit calibrate robot --optiodom "
        f"DIR ... -o FILE` (or add [noise] with k_left, k_right in m^1/2); or "
        f"{alt}pass --no-noise for a covariance without wheel noise"
    )


def robot_and_noise(
    args: argparse.Namespace, command: str
) -> tuple[DiffDrive, WheelNoise | ErrorModel]:
    """The robot and error model of ``--robot FILE`` (a WheelNoise, or WheelNoise +
    SlipNoise); a file without ``[noise]`` is refused (module docstring) unless
    ``--no-noise`` (then, and with it, the noise is zero). ``args.limits`` becomes the
    file's bounds of the robot's motion (its ``[limits]``, else the defaults), and
    ``args.systematic`` its ``[systematic]`` table (a SystematicUncertainty, for the
    library to add to every covariance), None without one or with ``--no-noise``."""
    from odokit.core.error_model import WheelNoise
    from odokit.io.robot_file import read_robot

    rf = read_robot(args.robot)
    args.limits = rf.limits
    args.systematic = rf.systematic
    if getattr(args, "no_noise", False):
        args.systematic = None
        return rf.robot, WheelNoise()
    if rf.noise is None:
        raise _refusal(args.robot, command, flags=False)
    return rf.robot, rf.noise


def fill_noise(args: argparse.Namespace, rf: RobotFile | None, needs_noise: bool = True) -> None:
    """Fill ``--k-left``, ``--k-right`` not given from the robot file ``rf``, else 0.

    With ``--no-noise`` both are 0 (and giving one of them is an error). A robot file
    without ``[noise]`` is refused when a flag is missing, unless ``needs_noise`` is False
    (the command will not use them). Commands without the noise flags are left alone.
    ``args.slip`` becomes the robot file's SlipNoise (zero without a file, without one in
    the file, or with ``--no-noise``), whether or not the flags are given: the flags set
    the wheel noise only.
    """
    if not all(hasattr(args, k) for k in NOISE_FLAGS):
        return
    from odokit.core.error_model import SlipNoise, robot_noise

    given = [k for k in NOISE_FLAGS if getattr(args, k) is not None]
    args.slip = SlipNoise()
    if getattr(args, "no_noise", False):
        if given:
            flags = " and ".join("--" + k.replace("_", "-") for k in given)
            raise OdokitInputError(f"--no-noise and {flags} contradict each other: give one")
        args.k_left = args.k_right = 0.0
        return
    wheels = None
    if rf is not None and rf.noise is not None:
        wheels, args.slip = robot_noise(rf.noise)
    if rf is not None and len(given) < len(NOISE_FLAGS):
        if wheels is not None:
            for k in NOISE_FLAGS:
                if getattr(args, k) is None:
                    setattr(args, k, getattr(wheels, k))
        elif needs_noise:
            raise _refusal(args.robot, getattr(args, "command", None) or "this command", True)
    for k in NOISE_FLAGS:
        if getattr(args, k) is None:
            setattr(args, k, 0.0)


def flag_noise(args: argparse.Namespace) -> WheelNoise | ErrorModel:
    """The error model of the filled noise flags (:func:`fill_noise`): ``WheelNoise(--k-left,
    --k-right)`` plus the robot file's SlipNoise when it is nonzero."""
    from odokit.core.error_model import WheelNoise

    wheels = WheelNoise(args.k_left, args.k_right)
    slip: SlipNoise | None = getattr(args, "slip", None)
    return wheels + slip if slip else wheels


def refuse_slip(args: argparse.Namespace, what: str, instead: str) -> None:
    """Refuse (one line, exit 2) a robot file's nonzero SlipNoise where ``what`` (the model
    a command computes) cannot carry it, rather than drop it silently; ``instead``: what
    carries it."""
    if getattr(args, "slip", None):
        raise OdokitInputError(
            f"{args.robot}: the robot's [noise] has SlipNoise terms (along, turn_along, "
            f"turn_heading) that {what} cannot carry; {instead} carries them (or use a "
            "robot file without them)"
        )


class Progress:
    """A progress bar on stderr (tqdm) when ``enabled``, shown only once the work has run
    ``delay`` seconds (then redrawn every second, so a long step without updates still
    shows its elapsed time); erased when done. Use ``with``; disabled, it does nothing
    and tqdm is not imported."""

    def __init__(
        self,
        enabled: bool,
        total: float | None,
        *,
        unit: str,
        desc: str,
        delay: float = 2.0,
        file: TextIO | None = None,
        **kwargs: Any,
    ) -> None:
        self.bar: Any = None
        if not enabled:
            return
        import threading

        from tqdm import tqdm

        self._stop = threading.Event()
        self.bar = tqdm(
            total=total,
            unit=unit,
            desc=desc,
            delay=delay,
            leave=False,
            file=file if file is not None else sys.stderr,
            **kwargs,
        )
        self._ticker = threading.Thread(target=self._tick, args=(delay,), daemon=True)
        self._ticker.start()

    def _tick(self, delay: float) -> None:
        if self._stop.wait(delay + 0.05):
            return
        self.bar.update(0)  # the first drawing, once the delay has passed
        while not self._stop.wait(1.0):
            self.bar.refresh()

    def update(self, n: float = 1, step: str | None = None) -> None:
        """``n`` more done; ``step``: what is being done now (shown beside the bar)."""
        if self.bar is None:
            return
        if step is not None:
            self.bar.set_postfix_str(step, refresh=False)
        self.bar.update(n)

    def close(self) -> None:
        if self.bar is None:
            return
        self._stop.set()
        self._ticker.join()
        self.bar.close()

    def advance_to(self) -> Callable[[int, int], None]:
        """A ``progress(done, total)`` callable for the library (``simulate``) that moves
        this bar to ``done``."""
        last = [0]

        def advance(done: int, total: int) -> None:
            self.update(done - last[0])
            last[0] = done

        return advance

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def add_run_sources(p: argparse.ArgumentParser, csv_help: str, *, required: bool = True) -> None:
    """Where runs with ground truth come from (calibrate, validate): ``--optiodom DIR ...``,
    ``--csv FILE ...`` (repeated: one recording set each) or ``--bundled KIND`` (one of
    them; not ``required`` when a command checks that itself), and ``--day`` of the
    bundled."""
    src = p.add_mutually_exclusive_group(required=required)
    src.add_argument("--optiodom", nargs="+", metavar="DIR", help="OptiOdom set folders")
    src.add_argument("--csv", nargs="+", action="append", metavar="FILE", help=csv_help)
    src.add_argument(
        "--bundled",
        choices=["square", "circular", "ivanjko", "all"],
        default=None,
        help="the OptiOdom sets of that kind shipped with odokit (a real robot's runs)",
    )
    p.add_argument(
        "--day",
        choices=["2020-12", "2020-06"],
        default=None,
        help="recording day of --bundled (default 2020-12; 2020-06 is held out for validate)",
    )


def run_sources_of(args: argparse.Namespace) -> RunSources:
    """The runs ``add_run_sources`` parsed; ``--day`` refused without ``--bundled`` (it was
    ignored silently), default 2020-12 (``args.day`` set to it)."""
    from odokit.io.optiodom import run_sources

    if args.day is not None and not args.bundled:
        raise OdokitInputError(f"--day {args.day} applies to --bundled (its runs' recording day)")
    args.day = args.day or "2020-12"
    return run_sources(optiodom=args.optiodom, csv=args.csv, bundled=args.bundled, day=args.day)

"""The ``odokit`` command.

One module per command, each with ``NAME``, ``add_parser(subparsers, parents)`` and
``run(args)`` (the layout of evo's command line); :data:`COMMAND_HELP` lists them in the
order of ``odokit --help``, and only the command run is imported and gets its parser.
Options shared by commands are the parent parsers of :mod:`odokit.cli._options`, so the
same flag means the same thing everywhere; heavy imports happen inside ``run``, so
``--help`` is fast: it imports argparse and this module, not typing nor
:mod:`odokit.cli._options`.

Errors in what the user gave end the command with exit status 2 and one line on stderr,
``odokit: error: ...``; nothing else is printed to stderr and no traceback is shown.
"""

from __future__ import annotations

import argparse
import re
import sys

from odokit.cli._signals import Terminated
from odokit.cli._signals import install as install_signal_handlers
from odokit.errors import OdokitInputError

TYPE_CHECKING = False  # typing itself is not imported: see odokit/__init__.py
if TYPE_CHECKING:
    from collections.abc import Sequence
    from types import ModuleType
    from typing import NoReturn

__all__ = ["COMMANDS", "COMMAND_HELP", "build_parser", "main"]

# name -> one-line help, in the order of ``odokit --help``: the commands' modules are
# imported only for the command run (each module's ``add_parser`` gives the same help;
# tests/core/test_fast_paths.py checks it)
COMMAND_HELP = {
    "predict": "pose and covariance after a sequence of wheel moves",
    "systematic": "pose error caused by parameter errors, and its sensitivities",
    "requirement": "how good must the sensors be for a required final accuracy",
    "simulate": "Monte Carlo of the wheel-noise model along a sequence of moves",
    "simulate-drive": "Monte Carlo of any drive on its example path vs the first-order covariance",
    "reproduce": "recompute a paper's tables, theory and simulation",
    "calibrate": "calibrate systematic (umbmark, trajectory) or random (noise) odometry errors",
    "tables": "recompute Chong & Kleeman's Tables 1-7 (theory) beside the printed values",
    "plot": "figures: ellipses along a path, covariance over time, UMBmark, Monte Carlo",
    "validate": "score a robot file's covariance on runs with ground truth (per kind of run)",
    "filter": "an EKF over an encoder log with absolute fixes; consistency figures",
    "demo": "the whole story on the bundled real robot: writes a report",
    "dead-reckon": "a whole encoder log to a trajectory with covariance (CSV, NPZ or TUM)",
    "ros-odometry": "JointState bag in, nav_msgs/Odometry (propagated covariance) and /tf out",
    "node": "run the ROS 2 node: JointState in, Odometry (propagated covariance) and /tf out",
    "export": "a calibrated robot to other software's configuration (ros2-control)",
    "example-data": "write a small example (log, fixes, robot file, ROS 2 bag) from a real run",
}


class CliError(Exception):
    """A usage error: reported as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors raise :class:`CliError` (one line, exit status 2)."""

    def error(self, message: str) -> NoReturn:
        raise CliError(message if self.prog == "odokit" else f"{self.prog}: {message}")


def command_module(name: str) -> ModuleType:
    """The module of the command ``name`` (``dead-reckon`` -> ``odokit.cli.dead_reckon``)."""
    import importlib

    return importlib.import_module(f"odokit.cli.{name.replace('-', '_')}")


def __getattr__(name: str) -> object:
    if name == "COMMANDS":  # the command modules, in the order of ``odokit --help``
        return tuple(command_module(n) for n in COMMAND_HELP)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser of the ``odokit`` command and its sub-commands (:data:`COMMAND_HELP`).

    Given the command line ``argv``, only the command it names gets its full sub-parser
    (the others: their name and one-line help, what ``odokit --help`` lists); without
    it, every command's."""
    from odokit import __version__

    parser = Parser(
        prog="odokit",
        description="Wheeled-robot odometry and its errors.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="run `odokit COMMAND --help` for a command's options and an example",
    )
    parser.add_argument("--version", action="version", version=f"odokit {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    chosen = next((a for a in argv if not a.startswith("-")), None) if argv is not None else None
    parents = None
    if argv is None or chosen in COMMAND_HELP:
        from odokit.cli._options import build_parents

        parents = build_parents()
    for name, help in COMMAND_HELP.items():
        if parents is not None and (argv is None or name == chosen):
            command = command_module(name)
            command.add_parser(sub, parents).set_defaults(func=command.run)
        else:  # only listed (the command run has its own parser)
            sub.add_parser(name, help=help)
    return parser


def _attach_negative_values(argv: list[str]) -> list[str]:
    """``--move -0.5,0.5`` -> ``--move=-0.5,0.5``: argparse takes a leading ``-`` followed by
    anything but a plain number for an option, and moves backward are negative."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if a.startswith("--") and "=" not in a and re.match(r"-[0-9.]", nxt):
            out.append(f"{a}={nxt}")
            i += 2
        else:
            out.append(a)
            i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``odokit`` console script; returns the exit status.

    0 on success; 2 for bad input or a refused output (one line ``odokit: error: ...`` on
    stderr); 1 when a simulation or the system fails (one line); 130 on Ctrl-C and 143 on
    SIGTERM (one line), after the outputs in progress are removed."""
    restore = install_signal_handlers()
    errors = [(stream, _tolerant(stream)) for stream in (sys.stdout, sys.stderr)]
    try:
        return _main(argv)
    finally:
        restore()
        for stream, previous in errors:
            if previous is not None:
                stream.reconfigure(errors=previous)  # type: ignore[union-attr]


def _tolerant(stream: object) -> str | None:
    """Let ``stream`` print what it cannot encode as backslash escapes, as Python's stderr
    does (a path that is not UTF-8, ``rob\\xff.toml``, holds a surrogate escape): the
    previous error handler, or None if it was not strict or cannot be reconfigured."""
    reconfigure = getattr(stream, "reconfigure", None)
    errors = getattr(stream, "errors", None)
    if reconfigure is None or errors != "strict":
        return None
    try:
        reconfigure(errors="backslashreplace")
    except (ValueError, OSError):  # pragma: no cover - a stream that refuses
        return None
    return "strict"


def _error(msg: object) -> None:
    print(f"odokit: error: {' '.join(str(msg).split())}", file=sys.stderr)


def quoted_text(obj: object) -> str:
    """``repr(obj)``, at most 40 characters."""
    r = repr(obj)
    return r if len(r) <= 40 else r[:37] + "..."


def _main(argv: Sequence[str] | None) -> int:
    argv = _attach_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = build_parser(argv).parse_args(argv)
        status: int = args.func(args)
        return status
    except (CliError, OdokitInputError) as exc:
        _error(exc)
        return 2
    except RuntimeError as exc:  # SimulationError, imported here: it needs numpy
        from odokit.errors import SimulationError

        if not isinstance(exc, SimulationError):
            raise
        _error(exc)
        return 1
    except Terminated:
        print("odokit: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("odokit: interrupted", file=sys.stderr)
        return 130
    except (UnicodeEncodeError, UnicodeDecodeError) as exc:  # a name not text (a file's)
        _error(f"cannot encode or decode {quoted_text(exc.object)}: {exc.reason}")
        return 2
    except BrokenPipeError:  # pragma: no cover - e.g. `odokit demo | head`
        return 0
    except OSError as exc:  # the system failed (disk full, ...): one line, no traceback
        name = f"{exc.filename}: " if exc.filename else ""
        _error(f"{name}{exc.strerror or exc}")
        return 1

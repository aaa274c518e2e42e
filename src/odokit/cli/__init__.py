"""The ``odokit`` command.

One module per command, each with ``NAME``, ``add_parser(subparsers, parents)`` and
``run(args)`` (the layout of evo's command line); :data:`COMMANDS` lists them in the order
of ``odokit --help``. Options shared by commands are the parent parsers of
:mod:`odokit.cli._options`, so the same flag means the same thing everywhere; heavy
imports happen inside ``run``, so ``--help`` is fast.

Errors in what the user gave end the command with exit status 2 and one line on stderr,
``odokit: error: ...``; nothing else is printed to stderr and no traceback is shown.
"""

from __future__ import annotations

import argparse
import re
import signal
import sys
from collections.abc import Sequence

from odokit.cli import (
    calibrate,
    dead_reckon,
    demo,
    example_data,
    export,
    plot,
    predict,
    reproduce,
    requirement,
    ros_odometry,
    simulate,
    systematic,
    tables,
)
from odokit.cli import filter as filter_command
from odokit.cli._options import CliError, Parser, build_parents
from odokit.errors import OdokitInputError

__all__ = ["COMMANDS", "build_parser", "main"]

COMMANDS = (
    predict,
    systematic,
    requirement,
    simulate,
    reproduce,
    calibrate,
    tables,
    plot,
    filter_command,
    demo,
    dead_reckon,
    ros_odometry,
    export,
    example_data,
)


def build_parser() -> argparse.ArgumentParser:
    """The parser of the ``odokit`` command and its sub-commands (:data:`COMMANDS`)."""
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
    parents = build_parents()
    for command in COMMANDS:
        command.add_parser(sub, parents).set_defaults(func=command.run)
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


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so that it unwinds like Ctrl-C: every
    ``atomic_file``/``atomic_dir`` removes its temporary and no partial output is left."""


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``odokit`` console script; returns the exit status.

    0 on success; 2 for bad input or a refused output (one line ``odokit: error: ...`` on
    stderr); 1 when a simulation or the system fails (one line); 130 on Ctrl-C and 143 on
    SIGTERM (one line), after the outputs in progress are removed."""
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: leave signals alone
        previous = None
    try:
        return _main(argv)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _error(msg: object) -> None:
    print(f"odokit: error: {' '.join(str(msg).split())}", file=sys.stderr)


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    argv = _attach_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
        status: int = args.func(args)
        return status
    except (CliError, OdokitInputError) as exc:
        _error(exc)
        return 2
    except RuntimeError as exc:  # SimulationError, imported here: it needs numpy
        from odokit.core.montecarlo import SimulationError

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
    except BrokenPipeError:  # pragma: no cover - e.g. `odokit demo | head`
        return 0
    except OSError as exc:  # the system failed (disk full, ...): one line, no traceback
        name = f"{exc.filename}: " if exc.filename else ""
        _error(f"{name}{exc.strerror or exc}")
        return 1

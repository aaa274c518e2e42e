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
import sys
from collections.abc import Sequence

from odokit.cli import (
    calibrate,
    dead_reckon,
    demo,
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
from odokit.core.montecarlo import SimulationError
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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``odokit`` console script; returns the exit status."""
    parser = build_parser()
    argv = _attach_negative_values(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
        status: int = args.func(args)
        return status
    except (CliError, OdokitInputError) as exc:
        msg = " ".join(str(exc).split())
        print(f"odokit: error: {msg}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"odokit: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("odokit: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # pragma: no cover - e.g. `odokit demo | head`
        return 0

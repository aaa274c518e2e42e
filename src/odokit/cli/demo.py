"""``odokit demo``: the whole story on the bundled real robot, as a report."""

from __future__ import annotations

import argparse

from odokit.cli._options import Parents, Subparsers, add_command, output_options

NAME = "demo"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    out = output_options(
        required=False,
        default="odokit-report",
        metavar="DIR",
        help="report folder (default odokit-report)",
        old_out=True,
    )
    return add_command(
        subparsers,
        NAME,
        help="the whole story on the bundled real robot: writes a report",
        description="Dead reckoning with covariance, UMBmark and trajectory calibration, the "
        "noise fit and validation on held-out runs of the bundled real robot, and a quick "
        "reproduction of the paper's tables; writes Markdown with PNG figures.",
        epilog="example:\n  odokit demo -o odokit-report",
        parents=[out],
    )


def run(args: argparse.Namespace) -> int:
    import sys

    from odokit.studies.report import write_report

    tty = sys.stderr.isatty()

    def note(msg: str) -> None:
        if tty:
            print(f"\r{msg:<50}", end="", file=sys.stderr, flush=True)

    path = write_report(args.output, force=args.force, note=note)
    if tty:
        print(file=sys.stderr)
    print(f"report written to {path}")
    return 0

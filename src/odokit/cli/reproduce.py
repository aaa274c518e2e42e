"""``odokit reproduce``: recompute a paper's tables, theory and simulation."""

from __future__ import annotations

import argparse

from odokit.cli._options import (
    Parents,
    Subparsers,
    add_command,
    count,
    output_options,
    refuse_overwrite,
    runs,
    seed,
)

NAME = "reproduce"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    out = output_options(
        required=False,
        default="odokit-reproduce",
        metavar="DIR",
        help="output folder (created; default odokit-reproduce)",
        old_out=True,
    )
    p = add_command(
        subparsers,
        NAME,
        help="recompute a paper's tables, theory and simulation",
        description="Recompute Chong & Kleeman 1997 Tables 1-7, theory and Monte Carlo, beside "
        "the printed values, each difference in Monte Carlo standard errors; writes "
        "Markdown and CSV.",
        epilog="example:\n  odokit reproduce chong-kleeman-1997 --quick -o results",
        parents=[out],
    )
    p.add_argument("paper", choices=["chong-kleeman-1997"])
    p.add_argument("--quick", action="store_true", help="1000 runs x 1000 partitions")
    p.add_argument(
        "--runs", type=runs, default=None, help="simulated runs (default 10000; 1000 quick)"
    )
    p.add_argument(
        "--partitions", type=count, default=None, help="parts per move (default 10000; 1000 quick)"
    )
    p.add_argument("--seed", type=seed, default=1997, help="integer seed >= 0 (default 1997)")
    p.add_argument("--workers", type=count, default=None, help="processes")
    return p


def run(args: argparse.Namespace) -> int:
    import sys

    from tqdm import tqdm

    from odokit.studies.reproduce import reproduce_chong_kleeman, write_reproduction

    runs = args.runs or (1000 if args.quick else 10_000)
    partitions = args.partitions or (1000 if args.quick else 10_000)
    refuse_overwrite(args.output, args.force, kind="reproduce")  # before the work
    # one step per setting (7 tables x 3 columns), shown on a terminal only
    bar = tqdm(
        total=21, unit="setting", desc="reproduce", disable=not sys.stderr.isatty(), leave=False
    )

    def note(msg: str) -> None:
        bar.set_postfix_str(msg)
        bar.update(1)

    try:
        rows, summary = reproduce_chong_kleeman(
            runs=runs, partitions=partitions, seed=args.seed, workers=args.workers, progress=note
        )
    finally:
        bar.close()
    md_path, csv_path = write_reproduction(args.output, rows, summary, force=args.force)
    print(f"wrote {md_path} and {csv_path} ({summary['seconds']} s)")
    return 0

"""``odokit tables``: Chong & Kleeman's Tables 1-7 (theory) beside the printed values."""

from __future__ import annotations

import argparse

from odokit.cli._options import Parents, Subparsers, add_command

NAME = "tables"


def add_parser(subparsers: Subparsers, parents: Parents) -> argparse.ArgumentParser:
    return add_command(
        subparsers,
        NAME,
        help="recompute Chong & Kleeman's Tables 1-7 (theory) beside the printed values",
        description="Recompute every 'Theory' cell of Chong & Kleeman's Tables 1-7 and print "
        "it beside the paper's value.",
        epilog="example:\n  odokit tables",
        parents=[],
    )


def run(args: argparse.Namespace) -> int:
    from odokit.studies.paper_tables import load_tables, theory_value

    cells = load_tables()
    print("Chong & Kleeman 1997, Tables 1-7, 'Theory' columns: printed vs odokit")
    print("(B = 0.4 m; difference in units of the last printed digit)\n")
    print(f"{'table':>5} {'col':>4} {'quantity':<12} {'printed':>12} {'odokit':>14} {'diff':>6}")
    worst = 0.0
    for c in cells:
        v = theory_value(c)
        diff = abs(v - c.printed) / c.last_digit
        flag = "" if c.status == "ok" else f"  [{c.status}]"
        if c.status == "ok":
            worst = max(worst, diff)
        print(
            f"{c.table:>5} {c.column:>4} {c.quantity:<12} {c.printed_text:>12} "
            f"{v:>14.7g} {diff:>6.2f}{flag}"
        )
    n_ok = sum(c.status == "ok" for c in cells)
    print(
        f"\n{n_ok} cells read cleanly agree to {worst:.2f} of a unit in the last printed digit;"
        f" {len(cells) - n_ok} cells are misprinted or imprecise in the paper (see the notes in"
        " odokit/data/chong_kleeman_1997_tables.csv)."
    )
    return 0

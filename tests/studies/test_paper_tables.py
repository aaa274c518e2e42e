"""Every "Theory" cell of Chong & Kleeman's Tables 1-7, from the cited data file."""

from __future__ import annotations

import pytest

from odokit.studies.paper_tables import TableCell, load_tables, theory_value

CELLS = load_tables()


def _id(c: TableCell) -> str:
    return f"T{c.table}-{c.column}-{c.quantity}"


def test_data_file_covers_all_seven_tables() -> None:
    assert {c.table for c in CELLS} == set(range(1, 8))
    # 9 quantities x 3 columns x 7 tables, less means stated once per table, less the
    # scrambled cells of Table 5 (II): at least 140 cells
    assert len(CELLS) >= 140


@pytest.mark.parametrize("cell", [c for c in CELLS if c.status == "ok"], ids=_id)
def test_cell_to_printed_precision(cell: TableCell) -> None:
    # one unit in the last printed digit: the paper rounds or truncates
    assert abs(theory_value(cell) - cell.printed) <= cell.last_digit


@pytest.mark.parametrize("cell", [c for c in CELLS if c.status == "misprint"], ids=_id)
def test_misprints_really_differ(cell: TableCell) -> None:
    # a misprint is off by many units, and the same quantity is printed right elsewhere
    assert abs(theory_value(cell) - cell.printed) > 10 * cell.last_digit
    twins = [
        c
        for c in CELLS
        if c.quantity == cell.quantity
        and c.status == "ok"
        and (c.d_left, c.d_right) == (cell.d_left, cell.d_right)
    ]
    assert twins and all(abs(theory_value(c) - c.printed) <= c.last_digit for c in twins)


@pytest.mark.parametrize("cell", [c for c in CELLS if c.status == "imprecise"], ids=_id)
def test_imprecise_cells_within_paper_arithmetic(cell: TableCell) -> None:
    v = theory_value(cell)
    assert abs(v - cell.printed) > cell.last_digit  # else it would be "ok"
    assert abs(v - cell.printed) <= 2e-6 * abs(cell.printed)

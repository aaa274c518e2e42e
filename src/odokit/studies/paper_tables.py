"""Chong & Kleeman's Tables 1-7 ("Theory" columns): the printed values and ours.

The printed values ship as package data (``data/chong_kleeman_1997_tables.csv`` and
``..._simul.csv``, with their citation and reading notes); :func:`theory_value`
recomputes a cell with :func:`odokit.dead_reckon`. Used by the tests, ``odokit demo``,
``odokit reproduce`` and the docs.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from importlib import resources

import numpy as np

from odokit.core.dead_reckoning import dead_reckon

__all__ = [
    "QUANTITIES",
    "TableCell",
    "load_simul",
    "load_tables",
    "settings",
    "table_quantities",
    "theory_value",
]

WHEEL_BASE = 0.4  # m, section 6.1


@dataclass(frozen=True)
class TableCell:
    """One printed "Theory" cell and the setting that produced it."""

    table: int
    column: str
    d_left: float
    d_right: float
    k_left: float
    k_right: float
    sigma_x0: float
    sigma_y0: float
    var_theta0: float
    quantity: str
    printed: float
    printed_text: str
    status: str
    note: str

    @property
    def cov0(self) -> np.ndarray:
        """Initial covariance diag(sigma_x0^2, sigma_y0^2, var_theta0)."""
        return np.diag([self.sigma_x0**2, self.sigma_y0**2, self.var_theta0])

    @property
    def last_digit(self) -> float:
        """One unit in the last printed digit."""
        mantissa, _, exponent = self.printed_text.lower().partition("e")
        decimals = len(mantissa.partition(".")[2])
        return 10.0 ** (-decimals + (int(exponent) if exponent else 0))


def load_tables() -> list[TableCell]:
    """All printed cells, in the order of the data file."""
    text = resources.files("odokit").joinpath("data/chong_kleeman_1997_tables.csv").read_text()
    lines = [ln for ln in text.splitlines() if not ln.startswith("#")]
    out = []
    for row in csv.DictReader(io.StringIO("\n".join(lines))):
        out.append(
            TableCell(
                table=int(row["table"]),
                column=row["column"],
                d_left=float(row["L"]),
                d_right=float(row["R"]),
                k_left=float(row["k_left"]),
                k_right=float(row["k_right"]),
                sigma_x0=float(row["sx0"]),
                sigma_y0=float(row["sy0"]),
                var_theta0=float(row["vt0"]),
                quantity=row["quantity"],
                printed=float(row["printed"]),
                printed_text=row["printed"],
                status=row["status"],
                note=row["note"],
            )
        )
    return out


def table_quantities(pose: np.ndarray, cov: np.ndarray, table: int) -> dict[str, float]:
    """The nine quantities the paper tabulates, from a mean pose and a covariance."""
    std = np.sqrt(np.diag(cov))
    corr_scale = 1.0 if table == 7 else 100.0
    return {
        "mean_x": float(pose[0]),
        "mean_y": float(pose[1]),
        "mean_theta": float(pose[2] % (2 * math.pi)),
        "std_x": float(std[0]),
        "std_y": float(std[1]),
        "std_theta": float(std[2]),
        "corr_xtheta": float(corr_scale * cov[0, 2] / (std[0] * std[2])),
        "corr_ytheta": float(corr_scale * cov[1, 2] / (std[1] * std[2])),
        "corr_xy": float(corr_scale * cov[0, 1] / (std[0] * std[1])),
    }


QUANTITIES = tuple(table_quantities(np.zeros(3), np.eye(3), 1))


def theory_value(cell: TableCell) -> float:
    """Our first-order value of ``cell`` (same units as printed)."""
    r = dead_reckon(
        [cell.d_left],
        [cell.d_right],
        WHEEL_BASE,
        cell.k_left,
        cell.k_right,
        cov0=cell.cov0,
    )
    return table_quantities(r.pose, r.cov, cell.table)[cell.quantity]


def settings() -> list[TableCell]:
    """One cell per (table, column): the 21 settings of Tables 1-7, in order."""
    seen: dict[tuple[int, str], TableCell] = {}
    for c in load_tables():
        seen.setdefault((c.table, c.column), c)
    return list(seen.values())


def load_simul() -> dict[tuple[int, str, str], tuple[float, str]]:
    """The printed "Simul" cells: ``(table, column, quantity) -> (value, note)``."""
    text = resources.files("odokit").joinpath("data/chong_kleeman_1997_simul.csv").read_text()
    lines = [ln for ln in text.splitlines() if not ln.startswith("#")]
    return {
        (int(r["table"]), r["column"], r["quantity"]): (float(r["printed"]), r["note"])
        for r in csv.DictReader(io.StringIO("\n".join(lines)))
    }

"""Reproduce Chong & Kleeman 1997, Tables 1-7: theory and simulation beside the printed values.

For each of the 21 settings (7 tables x 3 columns) the first-order theory
(:func:`odokit.dead_reckon`) and a Monte Carlo of the paper's size
(:func:`odokit.core.montecarlo.simulate`, by default 10^4 runs x 10^4 partitions) are set
beside the paper's printed "Theory" and "Simul" cells. Every difference from our theory is
expressed in Monte Carlo standard errors of the simulated quantity (Gaussian
approximations, :meth:`SimulationResult.standard_errors`), so a reader sees at once what
is sampling noise and what is not (Table 7: the first-order model failing).
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from odokit.core.dead_reckoning import DeadReckoning, dead_reckon
from odokit.core.montecarlo import SimulationResult, simulate
from odokit.errors import OdokitInputError
from odokit.io.outputs import atomic_dir, check_output
from odokit.studies.paper_tables import (
    QUANTITIES,
    WHEEL_BASE,
    TableCell,
    load_simul,
    load_tables,
    settings,
    table_quantities,
)

__all__ = ["ReproRow", "reproduce_chong_kleeman", "to_csv", "to_markdown", "write_reproduction"]

MARKDOWN_NAME = "chong_kleeman_1997.md"
CSV_NAME = "chong_kleeman_1997.csv"


@dataclass(frozen=True)
class ReproRow:
    """One quantity of one setting: printed and recomputed, theory and simulation."""

    table: int
    column: str
    quantity: str
    paper_theory: float | None
    theory: float
    paper_simul: float | None
    simul: float
    se: float
    z_simul: float  # (simul - theory) / se
    z_paper_simul: float | None  # (paper_simul - theory) / se


def _se(res: SimulationResult, quantity: str, table: int) -> float:
    se = res.standard_errors()
    i = {"x": 0, "y": 1, "theta": 2}
    kind, _, what = quantity.partition("_")
    if kind == "mean":
        return float(se["mean"][i[what]])
    if kind == "std":
        return float(se["std"][i[what]])
    a, b = {"xtheta": (0, 2), "ytheta": (1, 2), "xy": (0, 1)}[what]
    return float(se["corr"][a, b]) * (1.0 if table == 7 else 100.0)


def _rows(
    s: TableCell,
    theory: DeadReckoning,
    res: SimulationResult,
    theory_cells: dict[tuple[int, str, str], TableCell],
    simul_cells: dict[tuple[int, str, str], tuple[float, str]],
) -> list[ReproRow]:
    """One setting's rows: each quantity, first order against simulation and the paper."""
    out: list[ReproRow] = []
    tq = table_quantities(theory.pose, theory.cov, s.table)
    sq = table_quantities(res.pose, res.cov, s.table)
    for q in QUANTITIES:
        se = _se(res, q, s.table)
        th, sim = tq[q], sq[q]
        if q == "mean_theta":  # both modulo 2 pi: take the nearest representative
            sim = th + math.remainder(sim - th, 2 * math.pi)
        pt = theory_cells.get((s.table, s.column, q))
        if pt is None and q.startswith("mean"):  # means are printed once per table
            pt = theory_cells.get((s.table, "I", q))
        ps = simul_cells.get((s.table, s.column, q))
        out.append(
            ReproRow(
                table=s.table,
                column=s.column,
                quantity=q,
                paper_theory=None if pt is None else pt.printed,
                theory=th,
                paper_simul=None if ps is None else ps[0],
                simul=sim,
                se=se,
                z_simul=(sim - th) / se if se > 0 else math.nan,
                z_paper_simul=None if ps is None or se == 0 else (ps[0] - th) / se,
            )
        )
    return out


def reproduce_chong_kleeman(
    runs: int = 10_000,
    partitions: int = 10_000,
    seed: int = 1997,
    workers: int | None = None,
    engine: str = "auto",
    progress: Callable[[str], None] | None = None,
) -> tuple[list[ReproRow], dict[str, object]]:
    """All 21 settings; returns the rows and a summary (settings used, wall time, worst z).

    ``runs`` must be at least 2: the simulated covariance and its standard errors need two
    samples (with one, every correlation would be 0 / 0).
    """
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 2:
        raise OdokitInputError(f"runs must be a whole number >= 2, got {runs!r}")
    theory_cells = {(c.table, c.column, c.quantity): c for c in load_tables()}
    simul_cells = load_simul()
    rows: list[ReproRow] = []
    t0 = time.perf_counter()
    for idx, s in enumerate(settings()):
        if progress is not None:
            progress(f"Table {s.table} ({s.column})")
        theory = dead_reckon([s.d_left], [s.d_right], WHEEL_BASE, s.k_left, s.k_right, cov0=s.cov0)
        sub_seed = int(np.random.SeedSequence(seed, spawn_key=(idx,)).generate_state(1)[0])
        res = simulate(
            [s.d_left],
            [s.d_right],
            WHEEL_BASE,
            s.k_left,
            s.k_right,
            cov0=s.cov0,
            runs=runs,
            partitions=partitions,
            seed=sub_seed,
            workers=workers,
            engine=engine,
        )
        rows += _rows(s, theory, res, theory_cells, simul_cells)

    def worst(kind: str) -> float:
        zs = [abs(r.z_simul) for r in rows if r.table <= 6 and r.quantity.startswith(kind)]
        return round(max(zs), 2)

    summary: dict[str, object] = {
        "runs": runs,
        "partitions": partitions,
        "seed": seed,
        "engine": res.engine,
        "seconds": round(time.perf_counter() - t0, 1),
        "max_abs_z_tables_1_6_mean": worst("mean"),
        "max_abs_z_tables_1_6_std": worst("std"),
        "max_abs_z_tables_1_6_corr": worst("corr"),
    }
    return rows, summary


def to_csv(rows: list[ReproRow]) -> str:
    """All rows as CSV with a header line."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(asdict(rows[0])))
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if v is None else v) for k, v in asdict(r).items()})
    return buf.getvalue()


def _fmt(v: float | None, z: bool = False) -> str:
    if v is None:
        return ""
    return f"{v:+.2f}" if z else f"{v:.6g}"


def to_markdown(rows: list[ReproRow], summary: dict[str, object]) -> str:
    """A Markdown report: one table per paper table."""
    out = [
        "# Chong & Kleeman 1997, Tables 1-7, reproduced by odokit",
        "",
        f"Monte Carlo: {summary['runs']} runs x {summary['partitions']} partitions per "
        f"setting, seed {summary['seed']}, engine {summary['engine']}, "
        f"{summary['seconds']} s. Wheel base 0.4 m. Mean theta modulo 2 pi; correlations in "
        "percent (Tables 1-6) or as a fraction (Table 7). `z` columns: difference from "
        "odokit's first-order theory in Monte Carlo standard errors of the simulated "
        "quantity. The paper's Simul columns are one draw of the same size.",
        "",
        "Largest |z| of odokit's simulation against first-order theory over Tables 1-6: "
        f"standard deviations {summary['max_abs_z_tables_1_6_std']}, correlations "
        f"{summary['max_abs_z_tables_1_6_corr']}, means {summary['max_abs_z_tables_1_6_mean']}."
        " The large mean values are in the columns with the largest heading spread (III):"
        " the first-order mean is the noise-free path, while the heading uncertainty pulls "
        "the expected position inward (E[cos theta] = cos(mean) exp(-var/2)), a second-order "
        "effect the paper's own Simul means show too. Table 7 (k = 0.05 to 0.5 m^1/2) is "
        "where the first-order model fails outright: its z values are the size of that "
        "failure.",
    ]
    for t in sorted({r.table for r in rows}):
        out += [
            "",
            f"## Table {t}",
            "",
            "| col | quantity | theory (paper) | theory (odokit) | simul (paper) | "
            "simul (odokit) | SE | z odokit simul | z paper simul |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            if r.table != t:
                continue
            out.append(
                f"| {r.column} | {r.quantity} | {_fmt(r.paper_theory)} | {_fmt(r.theory)} | "
                f"{_fmt(r.paper_simul)} | {_fmt(r.simul)} | {r.se:.2g} | "
                f"{_fmt(r.z_simul, True)} | {_fmt(r.z_paper_simul, True)} |"
            )
    return "\n".join(out) + "\n"


def write_reproduction(
    out: str | Path, rows: list[ReproRow], summary: dict[str, object], *, force: bool = False
) -> tuple[Path, Path]:
    """Write ``out/chong_kleeman_1997.md`` and ``.csv``; returns their paths.

    ``out`` is a folder odokit owns (:func:`odokit.io.outputs.check_output`, kind
    ``reproduce``: ``force`` replaces only an earlier reproduction, a folder holding these
    two files and nothing else); it is built beside its target and swapped in complete.
    Check it before the computation with the same call, so a refusal comes at once.
    """
    target = check_output(out, kind="reproduce", force=force)
    with atomic_dir(target, force=force, kind="reproduce") as d:
        (d / MARKDOWN_NAME).write_text(to_markdown(rows, summary))
        (d / CSV_NAME).write_text(to_csv(rows))
    return target / MARKDOWN_NAME, target / CSV_NAME

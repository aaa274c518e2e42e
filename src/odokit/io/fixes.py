"""Absolute fixes (pose or position measurements) from a CSV file.

A header line naming the columns ``t, x, y, theta, var_x, var_y, var_theta`` (any order;
``theta`` and ``var_theta`` may be absent), then one fix per row: time (s), the measured
position (m) and heading (rad), and the variances of their errors. Leave ``theta`` and
``var_theta`` empty for a position-only fix. Each fix becomes a
:class:`odokit.core.ekf.Fix` (diagonal covariance). For example (a pose fix, then a
position-only fix)::

    t,x,y,theta,var_x,var_y,var_theta
    1.0,0.5,0.0,0.1,1e-4,1e-4,1e-3
    2.0,1.0,0.0,,1e-4,1e-4,
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from odokit.core.ekf import Fix
from odokit.errors import DataFormatError, FixesFormatError, OdokitInputError
from odokit.io._csv import CsvFile, number, short

__all__ = ["FIX_COLUMNS", "read_fixes"]

FIX_COLUMNS = ("t", "x", "y", "theta", "var_x", "var_y", "var_theta")
_REQUIRED = ("t", "x", "y", "var_x", "var_y")
# the variances read (m^2, rad^2): the squares of odokit.calibration.runs.SIGMA_RANGE
VAR_RANGE = (1e-12, 1e6)
# the largest coordinate read (m; rad for a heading), as a run's ground truth's
MAX_COORDINATE = 1e8


def read_fixes(path: str | Path) -> list[Fix]:
    """The fixes of a CSV file (module docstring), in the file's order.

    Raises :class:`FixesFormatError` (an :class:`~odokit.errors.OdokitInputError`) naming
    the file and row for an unreadable file (missing, not UTF-8, corrupt gzip), a header
    lacking a column, a row with more or fewer fields than the header, a value that is
    not a finite number, a heading without its variance (or the reverse), variances
    outside :data:`VAR_RANGE` or a coordinate beyond :data:`MAX_COORDINATE`. The file is
    read as :mod:`odokit.io.logs` reads logs (a
    byte-order mark ignored, gzip read as it is).
    """
    try:
        with CsvFile(path) as f:
            f.column_index(_REQUIRED, what=f"expected {','.join(FIX_COLUMNS)}")
            names = f.header
            return [
                _fix(f.path, row, dict(zip(names, line.split(","), strict=True)))
                for chunk in f.chunks()
                for row, line in zip(chunk.rows, chunk.lines, strict=True)
            ]
    except FixesFormatError:
        raise
    except DataFormatError as exc:
        raise FixesFormatError(str(exc)) from None


def _fix(path: Path, row: int, r: dict[str, str]) -> Fix:
    def value(col: str) -> float:
        v = number(path, row, col, r.get(col, ""))
        if not math.isfinite(v):
            raise FixesFormatError(f"{path}: row {row}, column {col} is {v} (not finite)")
        return v

    given = [bool(r.get(c, "").strip()) for c in ("theta", "var_theta")]
    if given[0] != given[1]:
        raise FixesFormatError(
            f"{path}: row {row}: give theta and var_theta together (a pose fix) or leave "
            "both empty (a position fix)"
        )
    cols = ("x", "y", "theta") if given[0] else ("x", "y")
    t = value("t")  # the errors of number(): DataFormatError, made FixesFormatError above
    z = [value(c) for c in cols]
    var = [number(path, row, f"var_{c}", r.get(f"var_{c}", "")) for c in cols]
    lo, hi = VAR_RANGE
    if not all(lo <= v <= hi for v in var):
        raise FixesFormatError(
            f"{path}: row {row}: variances must be in {lo:g}..{hi:g} (m^2, rad^2: standard "
            f"deviations of a micrometre to a kilometre), got {short(str(var))}"
        )
    if max(abs(v) for v in z) > MAX_COORDINATE:
        raise FixesFormatError(
            f"{path}: row {row}: a fix beyond {MAX_COORDINATE:g} m (or rad) from the origin, "
            f"got {short(str(z))}"
        )
    try:
        return Fix(t, np.array(z), np.diag(var))
    except OdokitInputError as exc:
        raise FixesFormatError(f"{path}: row {row}: {' '.join(str(exc).split())}") from None

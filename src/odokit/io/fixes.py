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

import csv
from pathlib import Path

import numpy as np

from odokit.core.ekf import Fix
from odokit.errors import OdokitInputError
from odokit.io.optiodom import DataFormatError

__all__ = ["FIX_COLUMNS", "FixesFormatError", "read_fixes"]

FIX_COLUMNS = ("t", "x", "y", "theta", "var_x", "var_y", "var_theta")
_REQUIRED = ("t", "x", "y", "var_x", "var_y")


class FixesFormatError(DataFormatError):
    """A fixes file that cannot be read as documented; the message names the file (and
    the row, counting the header as row 1)."""


def read_fixes(path: str | Path) -> list[Fix]:
    """The fixes of a CSV file (module docstring), in the file's order.

    Raises :class:`FixesFormatError` (an :class:`~odokit.errors.OdokitInputError`) naming
    the file and row for an unreadable file, a header lacking a column, a value that is
    not a number, or variances that are not positive.
    """
    p = Path(path)
    try:
        with p.open(newline="") as fh:
            reader = csv.DictReader(fh)
            header = [h.strip() for h in reader.fieldnames or []]
            rows = list(reader)
    except OSError as exc:
        raise FixesFormatError(f"{p}: cannot read: {exc.strerror}") from exc
    except (UnicodeDecodeError, csv.Error) as exc:
        raise FixesFormatError(f"{p}: not a CSV text file ({exc})") from exc
    missing = [c for c in _REQUIRED if c not in header]
    if missing:
        raise FixesFormatError(
            f"{p}: header lacks column(s) {', '.join(missing)} "
            f"(expected {','.join(FIX_COLUMNS)}, has {','.join(header) or 'nothing'})"
        )
    return [_fix(p, i + 2, {k.strip(): v for k, v in r.items() if k}) for i, r in enumerate(rows)]


def _fix(path: Path, row: int, r: dict[str, str | None]) -> Fix:
    def value(col: str) -> float:
        text = (r.get(col) or "").strip()
        if not text:
            raise FixesFormatError(f"{path}: row {row}: column {col} is empty")
        try:
            return float(text)
        except ValueError:
            raise FixesFormatError(
                f"{path}: row {row}: column {col} is not a number: {text!r}"
            ) from None

    full = bool((r.get("theta") or "").strip()) and bool((r.get("var_theta") or "").strip())
    cols = ("x", "y", "theta") if full else ("x", "y")
    z = [value(c) for c in cols]
    var = [value(f"var_{c}") for c in cols]
    if not all(v > 0 for v in var):
        raise FixesFormatError(f"{path}: row {row}: variances must be > 0, got {var}")
    try:
        return Fix(value("t"), np.array(z), np.diag(var))
    except OdokitInputError as exc:
        raise FixesFormatError(f"{path}: row {row}: {' '.join(str(exc).split())}") from None

"""The examples run and print what their docstrings promise."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_systematic_errors_example() -> None:
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "systematic_errors.py")],
        capture_output=True,
        text=True,
        check=True,
    )
    lines = p.stdout.splitlines()
    closed = next(ln for ln in lines if ln.strip().startswith("closed"))
    assert "dx    +0.00 mm  dy    +0.00 mm  dtheta  +0.000 deg" in closed
    home = next(ln for ln in lines if ln.strip().startswith("back home"))
    assert "+0.00 mm" in home and "+0.000 deg" in home

"""Shared by the input-side tests: run the CLI, expect a one-line refusal, write and read
logs (``tests/io/test_inputs.py``, ``tests/io/test_robot_files.py``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odokit import DiffDrive, WheelNoise
from odokit.cli import main
from odokit.io.logs import LogColumns, iter_log_chunks

ROBOT = DiffDrive(0.3, 0.1, 0.102, 1000.0)
NOISE = WheelNoise(0.002, 0.003)
OPTIODOM_ROBOT = DiffDrive(0.2, 0.084, 0.084, 2796.8)  # the bundled robot's nominal geometry
GEOMETRY = "wheel_base = 0.3\nleft_diameter = 0.1\nright_diameter = 0.102\nticks_per_rev = 1000\n"


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_error_line(status: int, out: str, err: str) -> None:
    """Exit status 2, nothing on stdout, exactly one line on stderr, ``odokit: error: ...``."""
    assert status == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("odokit: error:"), err


def refused(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    """Exit status 2 and exactly one line on stderr, ``odokit: error: ...``; that line."""
    code, out, err = cli(capsys, *args)
    assert code == 2, (out, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("odokit: error: "), err
    return lines[0]


def write_log(path: Path, rows: list[str], header: str = "t,ticks_left,ticks_right") -> Path:
    path.write_text(header + "\n" + "".join(r + "\n" for r in rows))
    return path


def read_all(path: Path, columns: LogColumns | None = None, chunk_rows: int = 3) -> np.ndarray:
    cols = LogColumns() if columns is None else columns
    return np.concatenate(
        [np.column_stack(c) for c in iter_log_chunks(path, cols, chunk_rows=chunk_rows)]
    )

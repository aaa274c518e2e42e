"""Reading absolute fixes from CSV: pose and position fixes, errors naming file and row."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odokit.errors import FixesFormatError, OdokitInputError
from odokit.io.fixes import read_fixes


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "fixes.csv"
    p.write_text(text)
    return p


def test_pose_and_position_fixes_in_file_order(tmp_path: Path) -> None:
    p = write(
        tmp_path,
        "t,x,y,theta,var_x,var_y,var_theta\n2.0,1.0,0.5,0.1,1e-4,2e-4,1e-3\n1.0,3,4,,1e-2,1e-2,\n",
    )
    a, b = read_fixes(p)
    assert a.t == 2.0 and a.z.tolist() == [1.0, 0.5, 0.1]
    np.testing.assert_array_equal(a.cov, np.diag([1e-4, 2e-4, 1e-3]))
    assert b.t == 1.0 and b.z.tolist() == [3.0, 4.0] and b.cov.shape == (2, 2)


def test_columns_in_any_order_and_without_heading(tmp_path: Path) -> None:
    p = write(tmp_path, "var_y, var_x, y, x, t\n1e-2,1e-4,2,1,0.5\n")
    (f,) = read_fixes(str(p))
    assert f.z.tolist() == [1.0, 2.0] and np.diag(f.cov).tolist() == [1e-4, 1e-2]


def test_header_only_is_no_fixes(tmp_path: Path) -> None:
    assert read_fixes(write(tmp_path, "t,x,y,theta,var_x,var_y,var_theta\n")) == []


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty file (expected a header line)"),
        ("\n", "empty file (expected a header line)"),
        ("a,b\n", "header lacks column(s) t, x, y, var_x, var_y"),
        ("t,x,theta,var_x,var_y\n0,1,0,1,1\n", "header lacks column(s) y"),
        ("t,x,y,var_x,var_y\n0,1,2,1,1\n1,a,2,1,1\n", "row 3, column x is not a number: 'a'"),
        ("t,x,y,var_x,var_y\n0,1,,1,1\n", "row 2, column y is empty"),
        ("t,x,y,var_x,var_y\n0,1,2,1\n", "row 2 has 4 fields, fewer than the header's 5"),
        ("t,x,y,var_x,var_y\n0,1,2,0,1\n", "row 2: variances must be in 1e-12..1e+06"),
        ("t,x,y,var_x,var_y\n0,1,2,nan,1\n", "row 2: variances must be in 1e-12..1e+06"),
        ("t,x,y,var_x,var_y\n0,inf,2,1,1\n", "row 2, column x is inf (not finite)"),
    ],
)
def test_bad_files_name_the_file_and_row(tmp_path: Path, text: str, match: str) -> None:
    p = write(tmp_path, text)
    with pytest.raises(FixesFormatError) as info:
        read_fixes(p)
    assert str(p) in str(info.value) and match in str(info.value)
    assert isinstance(info.value, OdokitInputError)


def test_unreadable_file(tmp_path: Path) -> None:
    with pytest.raises(FixesFormatError, match="cannot read"):
        read_fixes(tmp_path / "none.csv")
    p = tmp_path / "bin.csv"
    p.write_bytes(b"\xff\xfe\x00t,x\n")
    with pytest.raises(FixesFormatError, match="row 1 is not UTF-8 text but UTF-16"):
        read_fixes(p)
    for codec in ("utf-16-le", "utf-16-be"):  # no byte order mark
        for text in ("t,x,y,theta\n1,0,0,0\n", "t\n"):
            p.write_bytes(text.encode(codec))
            with pytest.raises(FixesFormatError, match="row 1 is not UTF-8 text but UTF-16"):
                read_fixes(p)

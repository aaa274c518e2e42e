"""The OptiOdom reader: the bundled data and bad files."""

from __future__ import annotations

import gzip
import shutil
from pathlib import Path

import numpy as np
import pytest

from odokit.errors import DataFormatError
from odokit.io.optiodom import bundled_set_dirs, read_run_csv, read_set


def test_bundled_sets() -> None:
    dirs = bundled_set_dirs()
    assert len(dirs) == 15
    s = read_set(bundled_set_dirs("square")[0])
    assert s.set_id == "231220200029" and s.kind == "square" and s.side == 1.7
    assert s.ticks_per_rev == pytest.approx(2796.8)
    assert (s.wheel_base, s.right_diameter, s.left_diameter) == (0.2, 0.084, 0.084)
    r = s.runs[0]
    assert r.t.shape[0] == r.gt.shape[0] == r.ticks_left.shape[0] + 1
    assert np.array_equal(r.gt[0], [0, 0, 0])
    # columns: right first, then left (row 3 of run-01 reads ..., 6, 5)
    assert (r.ticks_right[1], r.ticks_left[1]) == (6.0, 5.0)
    assert [x.sense for x in s.runs] == ["cw"] * 3 + ["ccw"] * 3


def copy_set(tmp: Path) -> Path:
    src = bundled_set_dirs("ivanjko")[-1]
    dst = tmp / src.name
    shutil.copytree(src, dst)
    for p in dst.glob("*.gz"):
        p.with_suffix("").write_bytes(gzip.decompress(p.read_bytes()))
        p.unlink()
    return dst


def test_nan_in_a_run(tmp_path: Path) -> None:
    d = copy_set(tmp_path)
    run = sorted(d.glob("*_run-*.csv"))[0]
    lines = run.read_text().splitlines()
    lines[5] = ",".join(["0.25", "nan", *lines[5].split(",")[2:]])
    run.write_text("\n".join(lines))
    with pytest.raises(DataFormatError, match=rf"{run.name}: row 6, column 2 is nan"):
        read_set(d)


def test_empty_run(tmp_path: Path) -> None:
    d = copy_set(tmp_path)
    run = sorted(d.glob("*_run-*.csv"))[0]
    run.write_text("")
    with pytest.raises(DataFormatError, match=rf"{run.name}: empty file"):
        read_set(d)


def test_metadata_without_tick_resolution(tmp_path: Path) -> None:
    d = copy_set(tmp_path)
    meta = next(d.glob("*_metadata.csv"))
    meta.write_text(
        "\n".join(ln for ln in meta.read_text().splitlines() if not ln.startswith("encRes"))
    )
    with pytest.raises(
        DataFormatError, match=r"_metadata.csv: metadata lacks the encoder resolution"
    ):
        read_set(d)


def test_missing_folder_and_metadata(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="not a folder"):
        read_set(tmp_path / "nope")
    (tmp_path / "x").mkdir()
    with pytest.raises(DataFormatError, match=r"no x_metadata\.csv"):
        read_set(tmp_path / "x")


def test_plain_csv(tmp_path: Path) -> None:
    p = tmp_path / "run.csv"
    p.write_text("t,x,y,theta,ticks_left,ticks_right\n0,0,0,0,0,0\n0.05,0.01,0,0,10,12\n")
    r = read_run_csv(p)
    assert r.ticks_left.tolist() == [10.0] and r.ticks_right.tolist() == [12.0]
    p.write_text("t,x,y,theta,ticks_left\n0,0,0,0,0\n")
    with pytest.raises(DataFormatError, match="header lacks column"):
        read_run_csv(p)


def test_bundled_days_hold_the_documented_runs() -> None:
    from odokit.errors import DataFormatError
    from odokit.io.optiodom import bundled_set_dirs, read_set

    counts = {
        (day, kind): sum(len(read_set(d).runs) for d in bundled_set_dirs(kind, day))
        for day in ("2020-12", "2020-06")
        for kind in ("square", "circular", "ivanjko")
    }
    assert counts == {
        ("2020-12", "square"): 16,
        ("2020-12", "circular"): 22,
        ("2020-12", "ivanjko"): 24,
        ("2020-06", "square"): 28,
        ("2020-06", "circular"): 32,
        ("2020-06", "ivanjko"): 42,
    }
    assert {read_set(d).side for d in bundled_set_dirs("square", "2020-06")} == {0.75}
    with pytest.raises(DataFormatError, match="`day`"):
        bundled_set_dirs("square", "2021-01")
    with pytest.raises(DataFormatError, match="`kind`"):
        bundled_set_dirs("squares")


@pytest.mark.parametrize(
    "text",
    [
        "0,1,2\n0.5,1e-3,-2\n",  # plain: numpy's parser
        "0,1,2\n\n0.5,1e-3,-2\n\n",  # blank lines: rows keep their line numbers
        "0,1,2\r\n0.5,1e-3,-2\r\n",  # CRLF: the careful reader
        '"0",1,2\n0.5,1e-3,-2\n',  # quoted cells
        "0,1,2,\n0.5,1e-3,-2,,\n",  # a spreadsheet's trailing empty cells
        "0,1,2\n  \n0.5,1_000,-2\n",  # an underscore float() reads and numpy does not
    ],
)
def test_plain_tables_read_as_the_careful_reader_reads_them(
    tmp_path: Path, text: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    from odokit.io import optiodom

    p = tmp_path / "run.csv"
    p.write_bytes(text.encode())
    fast = optiodom._table(p, 3)
    monkeypatch.setattr(optiodom, "_plain_table", lambda text, ncol: None)
    careful = optiodom._table(p, 3)
    assert fast[1] == careful[1]
    np.testing.assert_array_equal(fast[0], careful[0])
    assert careful[0].shape == (2, 3)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("0,1,2\n0.5,1,#2\n", r"row 2 is not numeric"),  # '#' is no comment here
        ("0,1,2\n0.5,1\n", r"row 2 has 2 fields"),
        ("0,1,2\n\n0.5,inf,2\n", r"row 3, column 2 is inf"),
    ],
)
def test_plain_tables_refuse_what_the_careful_reader_refuses(
    tmp_path: Path, text: str, message: str
) -> None:
    from odokit.io import optiodom

    p = tmp_path / "run.csv"
    p.write_text(text)
    assert optiodom._plain_table(text, 3) is None
    with pytest.raises(DataFormatError, match=message):
        optiodom._table(p, 3)


def test_every_bundled_run_reads_the_same_through_numpys_parser(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from odokit.io import optiodom

    dirs = [*bundled_set_dirs(), *bundled_set_dirs(day="2020-06")]
    fast = [read_set(d) for d in dirs]
    monkeypatch.setattr(optiodom, "_plain_table", lambda text, ncol: None)
    careful = [read_set(d) for d in dirs]
    runs = 0
    for a, b in zip(fast, careful, strict=True):
        for ra, rb in zip(a.runs, b.runs, strict=True):
            for k in ("t", "gt", "ticks_left", "ticks_right"):
                np.testing.assert_array_equal(getattr(ra, k), getattr(rb, k))
            runs += 1
    assert runs == 164

"""Bad input is refused clearly (issue 13, the input side): robot files, encoder logs,
fixes, OptiOdom runs, counters and the examples of ``--help``.

Each test is one cause: the library raises an ``OdokitInputError`` naming the file (and
the row), the command exits with status 2 and one line ``odokit: error: ...``.
"""

from __future__ import annotations

import gzip
import itertools
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from input_helpers import (
    NOISE,
    ROBOT,
    cli,
    read_all,
    refused,
    write_log,
)
from odokit import dead_reckon
from odokit.core.counters import counter_increments, wrap_increment
from odokit.core.online import OdometryEstimator
from odokit.errors import CounterError, DataFormatError, FixesFormatError, OdokitInputError
from odokit.io.drive_file import read_drive_robot
from odokit.io.fixes import read_fixes
from odokit.io.logs import LogColumns
from odokit.io.optiodom import bundled_set_dirs, read_run_csv, read_set
from odokit.io.robot_file import write_robot


# ------------------------------------------------------------ 7. bad log data
def test_counter_wrap_without_counter_bits_is_refused(tmp_path: Path) -> None:
    rows = ["0.0,65530,100", "0.1,65534,104", "0.2,2,108", "0.3,6,112"]  # 16-bit wrap
    p = write_log(tmp_path / "log.csv", rows)
    with pytest.raises(DataFormatError, match=r"log.csv: row 4: column ticks_left jumps by -65532"):
        read_all(p, LogColumns(cumulative=True))
    got = read_all(p, LogColumns(cumulative=True, counter_bits=16), chunk_rows=1)
    assert got[:, 1].tolist() == [0, 4, 4, 4] and got[:, 2].tolist() == [0, 4, 4, 4]


def test_counter_bits_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    counts = np.cumsum(np.r_[0, np.full(30, 3000)]) + 60000  # wraps twice
    wrapped = counts % 2**16
    rows = [f"{0.1 * i:.1f},{wrapped[i]},{wrapped[i]}" for i in range(counts.size)]
    p = write_log(tmp_path / "log.csv", rows)
    robot = write_robot(tmp_path / "r.toml", ROBOT, NOISE)
    base = ["dead-reckon", str(p), "--robot", str(robot), "--cumulative", "--no-progress"]
    assert "row 4: column ticks_left jumps by -62536" in refused(
        capsys, *base, "-o", str(tmp_path / "a.csv")
    )
    out = tmp_path / "b.csv"
    code, _, err = cli(capsys, *base, "--counter-bits", "16", "-o", str(out), "--chunk-rows", "7")
    assert code == 0, err
    got = np.loadtxt(out, delimiter=",", skiprows=1)
    inc = np.r_[0, np.full(30, 3000.0)]
    ref = dead_reckon(
        *ROBOT.wheel_distances(inc, inc), ROBOT.wheel_base, NOISE.k_left, NOISE.k_right
    )
    np.testing.assert_allclose(got[:, 1:4], ref.poses[1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:, 4], ref.covs[1:, 0, 0], rtol=1e-12)
    # 30 x 3000 ticks of 0.31 mm: 28 m travelled, not the jump back of a wrap
    assert np.hypot(*np.diff(got[:, 1:3], axis=0).T).sum() == pytest.approx(28.5, abs=0.2)
    assert "--counter-bits applies to --cumulative" in refused(
        capsys, "dead-reckon", str(p), "--robot", str(robot), "--counter-bits", "16", "-o",
        str(tmp_path / "c.csv"),
    )  # fmt: skip
    assert "expected a counter width in bits, 2..64" in refused(
        capsys, *base, "--counter-bits", "1", "-o", str(tmp_path / "c.csv")
    )


@pytest.mark.parametrize(
    ("counts", "bits", "match"),
    [
        ([0, 32768], 16, r"row 3: `ticks_left` jumped by half the 16-bit range"),
        ([0, 70000], 16, r"row 3: `ticks_left` = 70000 is not a whole number in a 16-bit"),
        ([0, 1.5], 16, r"row 3: `ticks_left` = 1.5 is not a whole number"),
        ([0, -40000], 16, r"row 3: `ticks_left` = -40000 is not a whole number"),
    ],
)
def test_counter_readings_that_cannot_be(
    tmp_path: Path, counts: list[float], bits: int, match: str
) -> None:
    p = write_log(tmp_path / "log.csv", [f"{i},{c},0" for i, c in enumerate(counts)])
    with pytest.raises(DataFormatError, match=match):
        read_all(p, LogColumns(cumulative=True, counter_bits=bits))


def test_signed_counters_and_counts_that_never_wrap(tmp_path: Path) -> None:
    p = write_log(tmp_path / "log.csv", ["0,32766,-2", "1,-32768,1", "2,-32767,-32768"])
    got = read_all(p, LogColumns(cumulative=True, counter_bits=16))
    assert got[:, 1].tolist() == [0, 2, 1] and got[:, 2].tolist() == [0, 3, -32769 + 65536]
    big = write_log(tmp_path / "big.csv", ["0,0,0", "1,100000,5"])  # 17-bit step, 64-bit counter
    assert read_all(big, LogColumns(cumulative=True, counter_bits=64))[1, 1] == 100000
    with pytest.raises(DataFormatError, match="counter wrap-around"):
        read_all(big, LogColumns(cumulative=True))


def test_counter_bits_is_for_cumulative_ticks() -> None:
    with pytest.raises(OdokitInputError, match="cumulative tick counts only"):
        LogColumns(counter_bits=16)
    with pytest.raises(OdokitInputError, match="cumulative tick counts only"):
        LogColumns(cumulative=True, distances=True, counter_bits=16)
    with pytest.raises(OdokitInputError, match=r"`counter_bits` in 2..64, got 65"):
        LogColumns(cumulative=True, counter_bits=65)


@given(
    bits=st.sampled_from([8, 16, 32]),
    steps=st.lists(st.integers(-100, 100), min_size=1, max_size=30),
    start=st.integers(0, 2**8 - 1),
)
def test_counter_increments_are_the_online_estimators(
    bits: int, steps: list[int], start: int
) -> None:
    """The log reader's unwrapping and the estimator's are the same rule."""
    m = 2**bits
    true = np.cumsum([start, *steps])
    readings = [int(c) % m for c in true]
    inc = counter_increments(readings, bits)
    assert inc.tolist() == [0, *steps]
    scalar = [wrap_increment(b, a, bits) for a, b in itertools.pairwise(readings)]
    assert scalar == steps
    est = OdometryEstimator(ROBOT, NOISE, counter_bits=bits)
    for i, c in enumerate(readings):
        est.update(float(i), c, c)
    dl = np.asarray(steps) * ROBOT.left_distance_per_tick
    dr = np.asarray(steps) * ROBOT.right_distance_per_tick
    np.testing.assert_allclose(est.pose, dead_reckon(dl, dr, ROBOT.wheel_base).pose, atol=1e-12)


def test_counter_error_knows_its_index() -> None:
    with pytest.raises(CounterError) as info:
        counter_increments([0, 1, 2, 130], 8)
    assert info.value.index == 3 and "half the 8-bit range" in str(info.value)


@pytest.mark.parametrize(
    ("rows", "match"),
    [
        (["0.0,1,1", "0.1,1,1", "0.1,1,1"], r"row 4: time 0.1 does not increase \(row 3 has 0.1\)"),
        (["0.0,1,1", "0.2,1,1", "0.1,1,1"], r"row 4: time 0.1 does not increase"),
        (["0,1,1", "1,1,1", "2,1,1", "3,1,1", "2.5,1,1"], r"row 6: time 2.5 .*row 5 has 3.0"),
        (["0.0,1,1", "0.1,1,1,7"], r"row 3 has 4 fields, more than the header's 3"),
        (["0.0,1,1", "0.1,1"], r"row 3 has 2 fields, fewer than the header's 3"),
        (["0.0,1,1", "0.1,1,x"], r"row 3, column ticks_right is not a number: 'x'"),
        (["0.0,1,1", "0.1,,1"], r"row 3, column ticks_left is empty"),
        (["0.0,1,1", "nan,1,1"], r"row 3, column t is nan"),
        (["0.0,1,1", "0.1,inf,1"], r"row 3, column ticks_left is inf"),
        (["0.0,1,1", "# 0.1,1,1"], r"row 3, column t is not a number"),
        ([], "no data rows"),
    ],
)
def test_bad_log_rows_are_refused_with_their_row(
    tmp_path: Path, rows: list[str], match: str
) -> None:
    p = write_log(tmp_path / "log.csv", rows)
    with pytest.raises(DataFormatError, match=match) as info:
        read_all(p, chunk_rows=1)  # across chunk boundaries too
    assert str(p) in str(info.value)


def test_blank_rows_and_crlf_are_fine(tmp_path: Path) -> None:
    p = tmp_path / "log.csv"
    p.write_bytes(b"t,ticks_left,ticks_right\r\n0,1,2\r\n\r\n1,3,4\r\n\n")
    assert read_all(p).tolist() == [[0, 1, 2], [1, 3, 4]]
    p.write_bytes(b"t,ticks_left,ticks_right\n0,1,2\n\n1,3\n")
    with pytest.raises(DataFormatError, match="row 4 has 2 fields"):
        read_all(p)


def test_log_errors_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = write_robot(tmp_path / "r.toml", ROBOT, NOISE)
    p = write_log(tmp_path / "log.csv", ["0.0,1,1", "0.0,1,1"])
    line = refused(
        capsys, "dead-reckon", str(p), "--robot", str(robot), "-o", str(tmp_path / "o.csv")
    )
    assert f"{p}: row 3: time 0.0 does not increase" in line
    missing = str(tmp_path / "none.csv")
    line = refused(
        capsys, "dead-reckon", missing, "--robot", str(robot), "-o", str(tmp_path / "o.csv")
    )
    assert f"{missing}: cannot read: No such file or directory" in line
    folder = tmp_path / "a_folder"  # a folder as the log (the output beside it, not in it)
    folder.mkdir()
    line = refused(
        capsys, "dead-reckon", str(folder), "--robot", str(robot), "-o", str(tmp_path / "o.csv")
    )
    assert "cannot read" in line


# ------------------------------------------------------------ 9, 13: encodings, gzip
def test_byte_order_mark_in_a_log_header(tmp_path: Path) -> None:
    p = tmp_path / "log.csv"
    p.write_bytes("\ufefft,ticks_left,ticks_right\n0,1,2\n1,3,4\n".encode())
    assert read_all(p).tolist() == [[0, 1, 2], [1, 3, 4]]


def test_non_utf8_log_names_the_row(tmp_path: Path) -> None:
    p = tmp_path / "log.csv"
    p.write_bytes(b"t,ticks_left,ticks_right\n0,1,2\n1,3,4\xff\n")
    with pytest.raises(DataFormatError, match=r"log.csv: row 3 is not UTF-8 text \(byte 0xff\)"):
        read_all(p)
    p.write_bytes(b"t,ticks_\xe9left,ticks_right\n")
    with pytest.raises(DataFormatError, match=r"row 1 is not UTF-8"):
        read_all(p)


def test_gzip_logs_are_read_and_corrupt_ones_refused(tmp_path: Path) -> None:
    text = "t,ticks_left,ticks_right\n" + "".join(f"{i},{i % 5},{i % 7}\n" for i in range(2000))
    plain = tmp_path / "log.csv"
    plain.write_text(text)
    gz = tmp_path / "log.csv.gz"
    gz.write_bytes(gzip.compress(text.encode()))
    np.testing.assert_array_equal(read_all(gz, chunk_rows=100), read_all(plain, chunk_rows=100))
    (tmp_path / "log2.csv").write_bytes(gz.read_bytes())  # named .csv, still gzip
    assert read_all(tmp_path / "log2.csv").shape == (2000, 3)
    truncated = tmp_path / "t.csv.gz"
    truncated.write_bytes(gz.read_bytes()[: len(gz.read_bytes()) // 2])
    with pytest.raises(DataFormatError, match=r"t.csv.gz: corrupt or truncated gzip data"):
        read_all(truncated, chunk_rows=100)
    corrupt = tmp_path / "c.csv.gz"
    corrupt.write_bytes(b"\x1f\x8b" + bytes(range(200)))
    with pytest.raises(DataFormatError, match=r"c.csv.gz: corrupt or truncated gzip data"):
        read_all(corrupt)
    fake = tmp_path / "f.csv.gz"
    fake.write_text(text)
    with pytest.raises(DataFormatError, match=r"f.csv.gz: not a gzip file"):
        read_all(fake)


def test_truncated_gzip_optiodom_run(tmp_path: Path) -> None:
    src = bundled_set_dirs("square")[0]
    d = tmp_path / src.name
    shutil.copytree(src, d)
    run = sorted(d.glob("*_run-02.csv.gz"))[0]
    raw = run.read_bytes()
    run.write_bytes(raw[: len(raw) - 20])
    with pytest.raises(DataFormatError, match=r"_run-02.csv.gz: corrupt or truncated gzip data"):
        read_set(d)
    meta = sorted(d.glob("*_metadata.csv.gz"))[0]
    meta.write_bytes(gzip.compress("type,diff\nngear,43.7\xff\n".encode("latin-1")))
    with pytest.raises(DataFormatError, match=r"_metadata.csv.gz: row 2 is not UTF-8"):
        read_set(d)


# ------------------------------------------------------------ OptiOdom and plain CSV runs
def plain_set(tmp: Path) -> Path:
    src = bundled_set_dirs("square")[0]
    d = tmp / src.name
    shutil.copytree(src, d)
    for p in d.glob("*.gz"):
        p.with_suffix("").write_bytes(gzip.decompress(p.read_bytes()))
        p.unlink()
    return d


@pytest.mark.parametrize(
    ("row", "match"),
    [
        ("0.15,0.1,,0.2,1,2", r"row 4 has 6 fields \(1 empty\), expected 6 numbers"),  # no shift
        ("0.15,0.1,0.2,0.3,1,2,3", r"row 4 has 7 fields"),
    ],
)
def test_optiodom_rows_with_missing_or_extra_values(tmp_path: Path, row: str, match: str) -> None:
    d = plain_set(tmp_path)
    run = sorted(d.glob("*_run-01.csv"))[0]
    lines = run.read_text().splitlines()
    run.write_text("\n".join([*lines[:3], row, *lines[4:]]) + "\n")
    with pytest.raises(DataFormatError, match=match):
        read_set(d)


def test_plain_csv_runs(tmp_path: Path) -> None:
    p = tmp_path / "run.csv"
    head = "\ufefft,x,y,theta,ticks_left,ticks_right\n"
    p.write_text(head + "0,0,0,0,0,0\n0.1,0.01,0,0,5,6\n")
    r = read_run_csv(p)
    assert r.ticks_left.tolist() == [5] and r.ticks_right.tolist() == [6]
    p.write_text(head + "0,0,0,0,0,0\n0.1,0.01,0,0,5,6\n0.1,0.02,0,0,5,6\n")
    with pytest.raises(DataFormatError, match="time does not increase at row 4"):
        read_run_csv(p)
    p.write_text(head + "0,0,0,0,0,0\n0.1,0.01,0,0,5,6,9\n")
    with pytest.raises(DataFormatError, match="row 3 has 7 fields, more than"):
        read_run_csv(p)


# ------------------------------------------------------------ fixes
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("t,x,y,var_x,var_y\nnan,1,2,1,1\n", r"row 2, column t is nan \(not finite\)"),
        ("t,x,y,var_x,var_y\nnow,1,2,1,1\n", r"row 2, column t is not a number: 'now'"),
        ("t,x,y,var_x,var_y\n0,1,2,1,1,5\n", r"row 2 has 6 fields, more than the header's 5"),
        ("t,x,y,theta,var_x,var_y,var_theta\n0,1,2,0.1,1,1,\n", r"row 2: give theta and var_t"),
        ("t,x,y,theta,var_x,var_y,var_theta\n0,1,2,,1,1,1\n", r"row 2: give theta and var_t"),
    ],
)
def test_bad_fixes(tmp_path: Path, text: str, match: str) -> None:
    p = tmp_path / "fixes.csv"
    p.write_text(text)
    with pytest.raises(FixesFormatError, match=match):
        read_fixes(p)


def test_fixes_encodings(tmp_path: Path) -> None:
    p = tmp_path / "fixes.csv"
    text = "t,x,y,var_x,var_y\n1.5,1,2,1e-4,1e-4\n"
    p.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert read_fixes(p)[0].t == 1.5
    gz = tmp_path / "fixes.csv.gz"
    gz.write_bytes(gzip.compress(text.encode()))
    assert read_fixes(gz)[0].z.tolist() == [1.0, 2.0]
    p.write_bytes(text.encode() + b"2,1,2,1e-4,1e-4 \xb5m\n")
    with pytest.raises(FixesFormatError, match=r"row 3 is not UTF-8 text"):
        read_fixes(p)


# ------------------------------------------------------------ 14. the examples of --help
def test_calibrate_help_examples_name_real_paths(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Every example of ``calibrate --help`` runs: those the README or docs/cli.md run (their
    jobs check each exits as documented, conftest.py's EARLY) are found there word for word;
    the others are run here."""
    import sys

    from odokit.cli import calibrate

    sys.path.insert(0, str(Path(__file__).parents[1] / "contract"))
    from test_readme_commands import ROOT, extract

    documented = {
        c.text.split("#")[0].strip()
        for doc in ("README.md", "docs/cli.md")
        for c in extract((ROOT / doc).read_text())
        if not c.not_run
    }
    monkeypatch.chdir(tmp_path)
    examples = [
        ln.strip() for ln in calibrate.EPILOG.splitlines() if ln.strip().startswith("odokit ")
    ]
    assert len(examples) >= 3
    here = [e for e in examples if e not in documented]
    assert len(here) < len(examples), "no help example is run by the documents' jobs"
    for example in here:
        code, _, err = cli(capsys, *example.split()[1:])
        assert code == 0, (example, err)
    assert here == [e for e in examples if "--drive" in e or "calibrate drive" in e], here
    assert read_drive_robot(tmp_path / "c.toml").drive.kind == "ackermann"


def test_float_readings_beyond_2_53_are_refused() -> None:
    with pytest.raises(CounterError, match=r"beyond 2\*\*53, where float64 readings lose ticks"):
        counter_increments([0.0, 2.0**60], 64)


def test_filter_reads_logs_as_dead_reckon_does(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A gzip log with a byte-order mark and ground truth; a Latin-1 log is refused."""
    robot = write_robot(tmp_path / "r.toml", ROBOT, NOISE)
    rows = [f"{0.1 * i:.1f},{10 + i % 3},{11 + i % 2},{0.01 * i},0,0" for i in range(30)]
    text = "\ufefft,ticks_left,ticks_right,gt_x,gt_y,gt_theta\n" + "\n".join(rows) + "\n"
    log = tmp_path / "log.csv.gz"
    log.write_bytes(gzip.compress(text.encode()))
    fixes = tmp_path / "fixes.csv"
    fixes.write_text("t,x,y,var_x,var_y\n1.0,0.1,0.0,1e-4,1e-4\n")
    args = ["filter", str(log), "--robot", str(robot), "--fixes", str(fixes), "--json"]
    code, out, err = cli(capsys, *args, "-o", str(tmp_path / "f.csv"))
    assert code == 0, err
    assert '"samples": 30' in out and '"nees_mean"' in out
    latin = tmp_path / "latin.csv"
    latin.write_bytes(text.encode("utf-8").replace(b"gt_theta", b"gt_\xe8"))
    args[1] = str(latin)
    line = refused(capsys, *args, "-o", str(tmp_path / "g.csv"))
    assert f"{latin}: row 1 is not UTF-8 text" in line


def test_dead_reckon_help_example_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from odokit.cli import build_parser

    monkeypatch.chdir(tmp_path)
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    epilog = sub.choices["dead-reckon"].epilog  # type: ignore[attr-defined]
    examples = [ln.split()[1:] for ln in epilog.splitlines() if ln.startswith("  odokit ")]
    assert [a[0] for a in examples] == ["example-data", "dead-reckon"]
    for argv in examples:
        code, _, err = cli(capsys, *argv, *(["--no-progress"] if argv[0] == "dead-reckon" else []))
        assert code == 0, (argv, err)
    assert np.loadtxt(tmp_path / "trajectory.csv", delimiter=",", skiprows=1).shape[1] == 10


@given(st.lists(st.integers(0, 5), min_size=1, max_size=12), st.booleans())
def test_field_counts_are_checked_row_by_row(
    tmp_path_factory: pytest.TempPathFactory, fields: list[int], crlf: bool
) -> None:
    """The vectorized count of fields finds the first bad row as a row-by-row count does."""
    p = tmp_path_factory.mktemp("f") / "log.csv"
    eol = "\r\n" if crlf else "\n"
    rows = [",".join(str(i + j) for j in range(k)) for i, k in enumerate(fields)]
    p.write_text(eol.join(["t,ticks_left,ticks_right", *rows]) + eol, newline="")
    bad = [i + 2 for i, k in enumerate(fields) if k not in (0, 3)]  # 0 fields: blank row
    if bad:
        with pytest.raises(DataFormatError, match=rf"row {bad[0]} has \d fields"):
            read_all(p, chunk_rows=2)
    elif any(fields):
        assert read_all(p, chunk_rows=2).shape == (sum(1 for k in fields if k), 3)

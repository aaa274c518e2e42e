"""Issue 21, the remaining items: a regression test per cause (items 5, 14, 19, 20, 22
and what an adversarial pass over the float options found)."""

from __future__ import annotations

import gzip
import json
import math
import os
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from input_helpers import NOISE, OPTIODOM_ROBOT, ROBOT, cli, read_all, refused
from odokit.core.counters import counter_increments
from odokit.errors import CounterError, OdokitInputError
from odokit.io.logs import LogColumns
from odokit.io.robot_file import write_robot


def _cumulative_log(path: Path, base: int, n: int = 60, mod: int | None = None) -> Path:
    rows = []
    for i in range(n):
        left, right = base + 7 * i, base + 9 * i
        if mod is not None:
            left, right = left % mod, right % mod
        rows.append(f"{0.01 * i:.2f},{left},{right}")
    path.write_text("t,ticks_left,ticks_right\n" + "\n".join(rows) + "\n")
    return path


# ------------------------------------------------ item 5: counts above 2**53, exactly
@pytest.mark.parametrize("base", [2**53 + 1, 2**62 + 3, -(2**63) + 5, 2**63 + 11])
@pytest.mark.parametrize("chunk_rows", [1, 7, 100_000])
def test_cumulative_integer_counts_are_differenced_exactly(
    tmp_path: Path, base: int, chunk_rows: int
) -> None:
    """Integer cells of cumulative tick columns are read as integers: the increments of
    counts beyond 2**53 (and beyond int64) are the increments from zero."""
    log = _cumulative_log(tmp_path / "big.csv", base)
    for bits in (None, 64):
        if bits is None and base >= 2**63:
            continue  # an unsigned 64-bit reading needs its counter's width
        got = read_all(log, LogColumns(cumulative=True, counter_bits=bits), chunk_rows)
        assert got[1:, 1].tolist() == [7.0] * 59 and got[1:, 2].tolist() == [9.0] * 59
        assert got[0, 1] == 0.0


def test_unsigned_64_bit_counts_wrap_exactly(tmp_path: Path) -> None:
    log = _cumulative_log(tmp_path / "u64.csv", 2**64 - 200, mod=2**64)
    got = read_all(log, LogColumns(cumulative=True, counter_bits=64), 5)
    assert got[1:, 1].tolist() == [7.0] * 59 and got[1:, 2].tolist() == [9.0] * 59


def test_dead_reckon_and_filter_of_big_counts_match_counts_from_zero(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robot = write_robot(tmp_path / "r.toml", ROBOT, NOISE)
    for base, name in ((0, "zero"), (2**53 + 1, "big")):
        log = _cumulative_log(tmp_path / f"{name}.csv", base)
        for bits in ([], ["--counter-bits", "64"]):
            out = tmp_path / f"{name}{len(bits)}.csv"
            code, _, err = cli(
                capsys,
                "dead-reckon",
                str(log),
                "--robot",
                str(robot),
                "-o",
                str(out),
                "--cumulative",
                *bits,
            )
            assert code == 0, err
    ref = np.loadtxt(tmp_path / "zero0.csv", delimiter=",", skiprows=1)
    for name in ("zero2", "big0", "big2"):
        got = np.loadtxt(tmp_path / f"{name}.csv", delimiter=",", skiprows=1)
        np.testing.assert_array_equal(got, ref)
    # theta of 59 x (7, 9) ticks: (531 pi 0.102 - 413 pi 0.1) / 1000 / 0.3
    assert ref[-1, 3] == pytest.approx((531 * 0.102 - 413 * 0.1) * np.pi / 1000 / 0.3)


def test_float_counts_beyond_2_53_are_refused_not_rounded(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A count written as a float (not a plain integer) beyond 2**53 cannot be exact."""
    log = tmp_path / "f.csv"
    log.write_text("t,ticks_left,ticks_right\n0,9007199254740993.0,1\n0.1,9007199254741000.0,2\n")
    robot = write_robot(tmp_path / "r.toml", ROBOT, NOISE)
    line = refused(
        capsys,
        "dead-reckon",
        str(log),
        "--robot",
        str(robot),
        "-o",
        str(tmp_path / "o.csv"),
        "--cumulative",
    )
    assert "row 2: column ticks_left is beyond 2**53" in line
    with pytest.raises(CounterError, match="beyond 2"):
        counter_increments(np.array([0.0, 2.0**60]), 64)


def test_counter_increments_of_python_ints_beyond_int64() -> None:
    inc = counter_increments([2**64 - 3, 2**64 - 1, 1, 2**63], 64)
    assert inc.tolist() == [0, 2, 2, 2**63 - 1]
    with pytest.raises(CounterError, match="range"):
        counter_increments([0, 2**64], 64)


# --------------------------------- item 14: line lengths capped, bad input quoted short
def _robot(tmp_path: Path) -> Path:
    path = tmp_path / "r.toml"
    return path if path.exists() else write_robot(path, ROBOT, NOISE)


def _dead_reckon(tmp_path: Path, capsys: pytest.CaptureFixture[str], log: Path) -> str:
    robot = _robot(tmp_path)
    return refused(
        capsys, "dead-reckon", str(log), "--robot", str(robot), "-o", str(tmp_path / "o.csv")
    )


def test_a_gzip_log_with_an_endless_header_is_refused_at_1_mib(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """50 MB of header (a few kB of gzip) is refused after reading 1 MiB, in a line."""
    log = tmp_path / "bomb.csv.gz"
    with gzip.open(log, "wb") as fh:
        for _ in range(50):
            fh.write(b"t" * 1_000_000)
        fh.write(b"\n0,1,1\n")
    line = _dead_reckon(tmp_path, capsys, log)
    assert line.endswith(
        "bomb.csv.gz: row 1 is longer than 1048576 bytes (1 MiB), no line of a CSV log; "
        "is this the right file?"
    )
    assert len(line) < 300


@pytest.mark.parametrize("where", ["middle", "last"])
def test_a_data_row_longer_than_1_mib_is_refused_naming_its_row(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], where: str
) -> None:
    long = "1," * 600_000 + "1"
    rows = ["0,1,1", "0.1,1,1", long] + (["0.3,1,1"] if where == "middle" else [])
    log = tmp_path / "long.csv"
    log.write_text("t,ticks_left,ticks_right\n" + "\n".join(rows) + "\n")
    line = _dead_reckon(tmp_path, capsys, log)
    assert "long.csv: row 4 is longer than 1048576 bytes" in line and len(line) < 300


def test_messages_quote_a_few_dozen_characters_of_a_wide_header(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    names = ",".join(f"column_{i}" for i in range(20_000))
    for header, rows in ((names, "1" + ",1" * 19_999), (f"t,{names},t", "0")):
        log = tmp_path / "wide.csv"
        log.write_text(f"{header}\n{rows}\n")
        line = _dead_reckon(tmp_path, capsys, log)
        assert len(line) < 400, line[:500]
    log.write_text(f"t,ticks_left,ticks_right,{names}\n0,1,1\n")
    line = _dead_reckon(tmp_path, capsys, log)
    assert "row 2 has 3 fields, fewer than the header's 20003" in line and len(line) < 400


# -------------------------- item 22: CR-only line ends, no header, overlong numbers
def test_another_separator_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A new user's semicolon (or tab) file got "header lacks column(s) ticks_left"."""
    log = tmp_path / "semi.csv"
    for sep, name in ((";", "semicolons"), ("\t", "tabs"), ("|", "bars")):
        log.write_text(sep.join(["t", "ticks_left", "ticks_right"]) + "\n" + sep.join("011") + "\n")
        line = _dead_reckon(tmp_path, capsys, log)
        assert f"semi.csv: the header is one field separated by {name}" in line
        assert "save it with commas" in line


def test_a_binary_file_is_not_called_a_text_with_old_line_ends(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A program or an image given as a log was called "old Mac CR line endings": a NUL in
    the first 4096 bytes is not text; bytes that are not UTF-8 are named as such."""
    log = tmp_path / "image.csv"
    log.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x00\x02\r\n")
    line = _dead_reckon(tmp_path, capsys, log)
    assert line.endswith("image.csv: not a text file (NUL bytes in its first 21 bytes): give "
                         "a CSV file (a header line, then comma-separated numbers; or a gzip "
                         "of one)")  # fmt: skip
    log.write_bytes(b"\x7fELF\x02\x01\x01\x00" + bytes(8) + b"\x03\x00>\x00\x01\x00\x00\x00" * 8)
    assert "not a text file (NUL bytes in its first 80 bytes)" in _dead_reckon(
        tmp_path, capsys, log
    )
    log.write_bytes(b"\xd6\x8a\rq\x01\r\xbf\n")
    assert "row 1 is not UTF-8 text (byte 0xbf)" in _dead_reckon(tmp_path, capsys, log)


def test_cr_only_line_endings_are_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "mac.csv"
    log.write_bytes(b"t,ticks_left,ticks_right\r0,1,1\r0.1,1,1\r")
    line = _dead_reckon(tmp_path, capsys, log)
    assert line.endswith(
        "mac.csv: lines end in a carriage return (CR) alone, an old Mac's line ending; save "
        "the file with LF (or CRLF) line endings"
    )
    log.write_bytes(b"t,ticks_left,ticks_right\r\n0,1,1\r\n0.1,1,1\r\n")  # CRLF is read
    robot = _robot(tmp_path)
    code, _, err = cli(
        capsys, "dead-reckon", str(log), "--robot", str(robot), "-o", str(tmp_path / "o.csv")
    )
    assert code == 0, err


def test_a_log_without_header_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "bare.csv"
    log.write_text("0,1,1\n0.1,1,1\n")
    line = _dead_reckon(tmp_path, capsys, log)
    assert line.endswith(
        "bare.csv: no header line: row 1 holds numbers only (0,1,1); the first line must "
        "name the columns (say t,ticks_left,ticks_right)"
    )


@pytest.mark.parametrize(
    ("cell", "what"),
    [
        (
            "1" * 1_000_000,
            "is a number of 1000000 characters ('11111111111111111111...); at most 100 are read",
        ),
        (
            "0." + "0" * 200 + "1",
            "is a number of 203 characters ('0.000000000000000000...); at most 100 are read",
        ),
        ("1e999", "is '1e999', beyond float64's range (|x| < 1.8e308) (expected a finite number)"),
        ("-1.5e400", "is '-1.5e400', beyond float64's range"),
    ],
)
def test_overlong_and_overflowing_numbers_are_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], cell: str, what: str
) -> None:
    log = tmp_path / "n.csv"
    log.write_text(f"t,ticks_left,ticks_right,note\n0,1,1,x\n0.1,{cell},1,x\n")
    line = _dead_reckon(tmp_path, capsys, log)
    assert f"n.csv: row 3, column ticks_left {what}" in line and len(line) < 300
    log.write_text(f"t,ticks_left,ticks_right,note\n0,1,1,{cell}\n0.1,1,1,x\n")
    robot = _robot(tmp_path)  # a long cell in a column not read is no matter
    code, _, err = cli(
        capsys, "dead-reckon", str(log), "--robot", str(robot), "-o", str(tmp_path / "o.csv")
    )
    assert code == 0, err


# --------------------------------- item 20: paths that are not UTF-8, --chunk-rows bounds
def test_a_path_that_is_not_utf8_is_printed_escaped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """stdout (strict UTF-8 under pytest, as under PYTHONIOENCODING=utf-8) prints a
    surrogate escape as a backslash escape, as stderr does."""
    robot = write_robot(tmp_path / os.fsdecode(b"rob\xff.toml"), ROBOT, NOISE)
    log = _cumulative_log(tmp_path / "log.csv", 0)
    out = tmp_path / os.fsdecode(b"o\xff.csv")
    code, stdout, err = cli(
        capsys, "dead-reckon", str(log), "--robot", str(robot), "-o", str(out), "--cumulative"
    )
    assert code == 0, err
    assert stdout.strip().endswith("o\\udcff.csv") and out.exists()
    line = refused(capsys, "dead-reckon", str(log), "--robot", str(robot) + "x", "-o", "o.csv")
    assert "rob\\udcff.tomlx: cannot read" in line


@pytest.mark.parametrize(
    "rows", ["0", "10000001", "100000000000", "999999999999999999999", "9" * 5000]
)
def test_chunk_rows_beyond_10_7_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], rows: str
) -> None:
    log = _cumulative_log(tmp_path / "log.csv", 0)
    robot = _robot(tmp_path)
    for command in ("dead-reckon", "filter"):
        line = refused(
            capsys,
            command,
            str(log),
            "--robot",
            str(robot),
            "-o",
            str(tmp_path / "o.csv"),
            "--chunk-rows",
            rows,
        )
        assert "argument --chunk-rows: expected" in line and len(line) < 200


def test_the_library_bounds_chunk_rows_as_the_cli_does(tmp_path: Path) -> None:
    from odokit.cli._options import MAX_CHUNK_ROWS as CLI_MAX
    from odokit.io.logs import MAX_CHUNK_ROWS, iter_log_chunks, read_wheel_log

    assert CLI_MAX == MAX_CHUNK_ROWS == 10**7
    log = _cumulative_log(tmp_path / "log.csv", 0)
    for bad in (0, 10**7 + 1, 10**21, 2.5, True, "5"):
        with pytest.raises(OdokitInputError, match=r"`chunk_rows` to be a whole number in 1\.\."):
            next(iter_log_chunks(log, chunk_rows=bad))  # type: ignore[arg-type]
        with pytest.raises(OdokitInputError, match="`chunk_rows`"):
            next(read_wheel_log(log, ROBOT, chunk_rows=bad))  # type: ignore[arg-type]
    assert len(read_all(log, chunk_rows=10**7)) == 60


# ------------- item 19 and the fixes (item 22): physical ranges of the noise settings
@pytest.mark.parametrize(
    "args",
    [
        ["--start-clock-sd", "1e160"],
        ["--start-clock-sd", "60.5"],
        ["--start-clock-sd", "14.6"],  # the ms calibrate robot prints, given as s
        ["--gt-sigma", "1e200,1e200,1e200"],
        ["--gt-sigma", "1e-300,1e-300,1e-300", "--no-noise"],
        ["--gt-sigma", "5e-324,1e-3,1e-3"],
        ["--fix-every", "10", "--fix-sigma", "1e-200,1e-200,1e-200"],
        ["--gt-sigma", "1e-7,1e-3,1e-3"],
        ["--fix-every", "10", "--fix-sigma", "1e-3,1e-3,1001"],
    ],
)
def test_validate_refuses_noise_settings_outside_their_physical_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str]
) -> None:
    robot = _robot(tmp_path)
    line = refused(capsys, "validate", "--bundled", "square", "--robot", str(robot), *args)
    assert "in 1e-06..1000" in line or "must be in 0..1 s" in line, line


def test_validate_scores_at_the_ends_of_the_ranges(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli(capsys, "example-data", str(tmp_path / "ex"))[0] == 0
    robot = tmp_path / "ex" / "robot.toml"  # the bundled runs' robot: their clocks align
    for args in (
        ["--gt-sigma", "1e-6,1e-6,1e-6", "--no-noise"],
        ["--gt-sigma", "1e3,1e3,1e3", "--start-clock-sd", "1"],
        ["--fix-every", "10", "--fix-sigma", "1e-6,1e-6,1e-6"],
    ):
        code, out, err = cli(
            capsys, "validate", "--bundled", "square", "--robot", str(robot), "--json", *args
        )
        assert code == 0, err
        scores = json.loads(out)
        assert scores["settings"]["gt_sigma"][0] in (1e-6, 1e3, 1e-3)
        flat = json.dumps(scores)
        assert "NaN" not in flat and "Infinity" not in flat


def test_the_library_holds_the_same_ranges() -> None:
    from odokit.calibration.runs import SIGMA_RANGE, as_gt_sigma
    from odokit.cli._options import SIGMA_RANGE as CLI_RANGE
    from odokit.core.stats import nees

    assert SIGMA_RANGE == CLI_RANGE == (1e-6, 1e3)
    assert as_gt_sigma((0, 1e-6, 1e3)).tolist() == [0, 1e-6, 1e3]
    for bad in ((1e-7, 1, 1), (1, 1, 1001), (1e200,) * 3):
        with pytest.raises(OdokitInputError, match=r"each 0 or in 1e-06\.\.1000"):
            as_gt_sigma(bad)
    with pytest.raises(OdokitInputError, match=r"`fix_sigma` .* each in 1e-06"):
        as_gt_sigma((0, 1, 1), "fix_sigma", positive=True)
    with pytest.raises(OdokitInputError, match="singular one"):
        nees([0.1, 0.0, 0.0], np.zeros((3, 3)))


@pytest.mark.parametrize(
    ("fix", "what"),
    [
        ("1e300,1e-300,1e-4", "variances must be in 1e-12..1e+06"),
        ("5e-324,1e-4,1e-4", "variances must be in 1e-12..1e+06"),
        ("0,1e-4,1e-4", "variances must be in 1e-12..1e+06"),
        ("1e-4,1e-4,1e-4", None),
    ],
)
def test_fix_variances_outside_a_nanometre_to_a_kilometre_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fix: str, what: str | None
) -> None:
    from odokit.io.fixes import read_fixes

    fixes = tmp_path / "fx.csv"
    fixes.write_text(f"t,x,y,theta,var_x,var_y,var_theta\n5,0.5,0,0,{fix}\n")
    if what is None:
        (f,) = read_fixes(fixes)
        assert np.diag(f.cov).tolist() == [1e-4] * 3
        return
    with pytest.raises(OdokitInputError, match=r"fx.csv: row 2: " + re.escape(what)):
        read_fixes(fixes)
    fixes.write_text("t,x,y,theta,var_x,var_y,var_theta\n5,1e9,0,0,1e-4,1e-4,1e-4\n")
    with pytest.raises(OdokitInputError, match=r"row 2: a fix beyond 1e\+08 m"):
        read_fixes(fixes)
    fixes.write_text(f"t,x,y,theta,var_x,var_y,var_theta\n5,{'1' * 400},0,0,1e-4,1e-4,1e-4\n")
    with pytest.raises(OdokitInputError, match=r"row 2, column x is a number of 400 characters"):
        read_fixes(fixes)


# --------------- item 6: extreme magnitudes for every float option of the fast commands
EXTREMES = ["1e300", "-1e300", "1e-300", "5e-324", "nan", "inf", "1e400", "9" * 23, "0", "-1"]
_P = ["--wheel-base", "0.3", "--k-left", "0.002", "--k-right", "0.003", "--move", "1,1"]
_FLOAT_OPTIONS = {
    ("predict", *_P, "--json"): ["--wheel-base", "--k-left", "--k-right", "--move", "--pose0"],
    (
        "predict",
        *_P,
        "--json",
        "--heading",
        "direct",
        "--gyro-density",
        "1e-4",
        "--speed",
        "0.5",
        "--compass-density",
        "1e-3",
        "--encoder-alpha",
        "0.1",
    ): ["--gyro-density", "--compass-density", "--speed", "--encoder-alpha", "--cov0-diag"],
    ("simulate", *_P, "--json", "--runs", "20", "--partitions", "5", "--seed", "1"): [
        "--k-left",
        "--move",
        "--cov0-diag",
    ],
    (
        "requirement",
        *_P,
        "--max-ellipse-95",
        "0.005",
        "--json",
        "--speed",
        "0.5",
        "--encoder-alpha",
        "0.1",
        "--gyro-density",
        "1e-4",
    ): ["--max-ellipse-95", "--speed", "--encoder-alpha", "--gyro-density", "--k-left"],
}


def _with(argv: tuple[str, ...], option: str, value: str) -> list[str]:
    out = list(argv)
    if option in ("--move", "--pose0", "--cov0-diag"):
        rest = {"--move": ",1", "--pose0": ",0,0", "--cov0-diag": ",1e-4,1e-4"}[option]
        value += rest
    if option in out:
        out[out.index(option) + 1] = value
    else:
        out += [option, value]
    return out


@pytest.mark.parametrize(
    ("argv", "option"), [(a, o) for a, opts in _FLOAT_OPTIONS.items() for o in opts]
)
def test_extreme_magnitudes_of_every_float_option(
    capsys: pytest.CaptureFixture[str], argv: tuple[str, ...], option: str
) -> None:
    """Each value runs (a finite JSON result) or is refused in one line, exit status 2."""
    for value in EXTREMES:
        code, out, err = cli(capsys, *_with(argv, option, value))
        assert code in (0, 2), (option, value, err)
        if code == 0:
            assert "NaN" not in out and "Infinity" not in out, (option, value, out[:300])
            json.loads(out)
        else:
            assert out == "" and len(err.splitlines()) == 1, (option, value, err)


def test_start_variances_are_bounded(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A heading variance beyond (2 pi)^2 made a fix's innovation covariance singular."""
    assert cli(capsys, "example-data", str(tmp_path / "ex"))[0] == 0
    ex = tmp_path / "ex"
    base = ["filter", str(ex / "log.csv"), "--robot", str(ex / "robot.toml"), "--fixes"]
    base += [str(ex / "fixes.csv"), "-o", str(tmp_path / "f.csv"), "--force", "--json"]
    for cov in ("1e-4,1e-4,1e300", "1e-4,1e-4,40", "1e31,1e-4,1e-4"):
        line = refused(capsys, *base, "--cov0-diag", cov)
        assert "--cov0-diag: the variance of" in line and "is at most" in line
    code, out, err = cli(capsys, *base, "--cov0-diag", "1e30,1e30,39.4")
    assert code == 0 and json.loads(out)["fixes_applied"] == 13, err
    line = refused(capsys, "predict", *_P, "--cov0", "1,0,0,0,1,0,0,0,1e300")
    assert "--cov0: the variance of theta is at most 39.48 (rad^2)" in line


def test_umbmark_side_and_a_vanishing_distance_per_tick(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from odokit import DiffDrive

    base = ["calibrate", "umbmark", "--bundled", "square", "--json"]
    for args in (["--side", "5e-324"], ["--side", "1e5"]):
        line = refused(capsys, *base, *args)
        assert "Expected `side` in" in line, line
    line = refused(capsys, *base, "--wheel-base", "1e300")  # before the side: the flag's unit
    assert "--wheel-base 1e+300 m is more than 20 m: given in mm?" in line
    line = refused(capsys, *base, "--ticks-per-rev", "5e-324")
    assert "left wheel's distance per tick" in line
    with pytest.raises(OdokitInputError, match="distance per tick"):
        DiffDrive(0.3, 1e300, 0.1, 1e-300)


# ------------------------- item 19: a ground truth far beyond any floor, in every command
@pytest.mark.parametrize(
    "command", [["validate"], ["calibrate", "noise"], ["calibrate", "trajectory"]]
)
def test_a_ground_truth_near_1e160_is_refused_before_the_clock_fit(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str]
) -> None:
    """The clock's alignment ran before the runs' check ("Residuals are not finite"); the
    reader's physics check of the ground truth now refuses it first, naming the file's row
    (the header is row 1)."""
    rows = [
        f"{0.05 * i:.2f},{0.0095 * i if i < 100 else 1e160},0,{0.001 * i},{30 + i % 3},{31 + i % 2}"
        for i in range(200)
    ]
    run = tmp_path / "run.csv"
    run.write_text("t,x,y,theta,ticks_left,ticks_right\n" + "\n".join(rows) + "\n")
    line = refused(capsys, *command, "--csv", str(run), "--robot", str(_robot(tmp_path)))
    assert f"{run}: row 102: the ground truth moves at 2e+161 m/s, beyond 20 m/s" in line


def test_the_library_still_bounds_a_ground_truth_given_as_arrays() -> None:
    """Runs built in Python skip the reader: check_runs bounds their positions itself."""
    from types import SimpleNamespace

    from odokit.calibration.runs import check_runs
    from odokit.errors import OdokitInputError

    gt = np.zeros((5, 3))
    gt[3, 0] = 1e160
    run = SimpleNamespace(
        t=np.arange(5) * 0.05, gt=gt, ticks_left=np.ones(4), ticks_right=np.ones(4)
    )
    with pytest.raises(
        OdokitInputError, match=r"within 1e\+08 m of the origin, got 1e\+160 m at row 3"
    ):
        check_runs([run])


def _set_copy(tmp_path: Path) -> Path:
    import shutil

    from odokit.io.optiodom import bundled_set_dirs

    src = bundled_set_dirs("square")[0]
    d = Path(shutil.copytree(src, tmp_path / src.name))
    for gz in d.glob("*.csv.gz"):  # plain CSV, to edit
        gz.with_suffix("").write_bytes(gzip.decompress(gz.read_bytes()))
        gz.unlink()
    return d


def test_optiodom_files_are_capped_and_quoted_short(tmp_path: Path) -> None:
    from odokit.io.optiodom import read_set

    d = _set_copy(tmp_path)
    meta = d / f"{d.name}_metadata.csv"
    text = meta.read_text()
    meta.write_text(text + "L," + "x" * 5000 + "\n")
    with pytest.raises(OdokitInputError, match=r"metadata L is not a number: 'xxx") as exc:
        read_set(d)
    assert len(str(exc.value)) < 300
    meta.write_text(text + "note," + "y" * (1 << 21) + "\n")
    with pytest.raises(OdokitInputError, match=r"row \d+ is longer than 1048576 bytes"):
        read_set(d)
    meta.write_text(text)
    run = sorted(d.glob("*_run-*.csv"))[0]
    run.write_text(run.read_text() + ",".join(["z" * 3000] * 6) + "\n")
    with pytest.raises(OdokitInputError, match="is not numeric") as exc:
        read_set(d)
    assert len(str(exc.value)) < 300


def test_filter_library_refuses_a_start_variance_no_start_has() -> None:
    """Issue 21 (left by the CLI bound): the library's filters refuse a cov0 whose heading
    variance exceeds (2 pi)^2 (or x, y beyond the unknown start's 1e30) instead of a
    LinAlgError, and name cov0='unknown' for a start nothing is known of."""
    from odokit import DiffDrive, WheelNoise
    from odokit.core.ekf import Fix, run_with_fixes

    robot = DiffDrive(0.3, 0.1, 0.1, 1000.0)
    d = np.full(5, 0.01)
    fixes = [(2, Fix(0.2, [0.0, 0.0, 0.0], np.eye(3) * 1e-4))]
    for cov0 in (np.diag([1e-4, 1e-4, 1e300]), np.diag([1e31, 1e-4, 1e-4])):
        with pytest.raises(OdokitInputError, match=r"`cov0`'s variances at most .*cov0='unknown'"):
            noise = WheelNoise(1e-3, 1e-3)
            run_with_fixes(d, d, np.full(5, 0.1), robot, fixes, noise=noise, cov0=cov0)


def test_validate_results_are_valid_json_whatever_the_clocks() -> None:
    """validate --json printed ``"clock_offset_se": Infinity`` for a run whose clock no data
    determined: every non-finite float of the result is null now (and the command prints
    with allow_nan=False, so a non-finite number that slipped through is an error)."""
    from odokit.calibration.validation import _finite_or_none

    out = _finite_or_none({"x": math.inf, "y": [1.0, math.nan], "z": (2.0, -math.inf)})
    assert out == {"x": None, "y": [1.0, None], "z": [2.0, None]}
    assert json.loads(json.dumps(out, allow_nan=False)) == out


def test_the_scores_csv_holds_no_inf(tmp_path: Path) -> None:
    """validate -o wrote `inf` for a clock no data determined; the cell is empty now (null in
    --json), and only that one: the other numbers as they are."""
    from dataclasses import replace

    from odokit.calibration.validation import validate
    from odokit.cli.validate import _write_csv
    from odokit.io.optiodom import bundled_set_dirs, read_set

    s = read_set(bundled_set_dirs("square")[0])
    res = validate(s.runs[:2], ["square"] * 2, ["a"] * 2, s.robot(), NOISE)
    res = replace(res, runs=(replace(res.runs[0], clock_offset_se=math.inf), res.runs[1]))
    _write_csv(str(tmp_path / "scores.csv"), res, False)
    header, first, second = (tmp_path / "scores.csv").read_text().splitlines()
    col = header.split(",").index("clock_offset_se_s")
    assert first.split(",")[col] == "" and float(second.split(",")[col]) > 0
    assert "inf" not in first and float(first.split(",")[3]) == pytest.approx(
        res.runs[0].nees, rel=1e-5
    )


@pytest.mark.parametrize("every", ["1e9", "0.001"])
def test_validate_fix_every_outside_the_runs_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], every: str
) -> None:
    """Seen by a new user: --fix-every 1e9 dropped the EKF columns without a word, 0.001
    (below the 0.05 s samples) was silently a fix every sample."""
    robot = write_robot(tmp_path / "r.toml", OPTIODOM_ROBOT, NOISE)  # the runs' wheels
    line = refused(capsys, "validate", "--bundled", "square", "--robot", str(robot),
                   "--fix-every", every)  # fmt: skip
    assert "Expected `fix_every` from the sample interval (0.05 s) to below the longest run" in line


def test_validate_takes_fix_every_as_any_real_number() -> None:
    """numpy scalars were refused as out of range; a bool is not a number of seconds."""
    from odokit.calibration.validation import _check_fix_every

    run = SimpleNamespace(t=np.arange(400) * 0.05)
    for ok in (np.int64(10), np.float32(10.0), 10, 0.05):
        _check_fix_every(ok, [run])  # type: ignore[list-item]
    with pytest.raises(OdokitInputError, match="`fix_every`"):
        _check_fix_every(True, [run])  # type: ignore[arg-type, list-item]


def test_day_without_bundled_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A new user's finding: --day with --csv or --optiodom was ignored without a word, and
    --side with calibrate noise."""
    from odokit.io.optiodom import bundled_set_dirs

    robot = _robot(tmp_path)
    d = str(bundled_set_dirs("square")[0])
    for cmd in (["validate", "--robot", str(robot)], ["calibrate", "umbmark"]):
        line = refused(capsys, *cmd, "--optiodom", d, "--day", "2020-06")
        assert line.endswith("--day 2020-06 applies to --bundled (its runs' recording day)")
    line = refused(capsys, "calibrate", "noise", "--optiodom", d, "--side", "1.0")
    assert line.endswith("--side applies to calibrate umbmark, not to calibrate noise")

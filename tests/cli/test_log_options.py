"""The log options behave the same in every command that reads a log (dead-reckon, filter,
plot path|covariance), through the one reading of the library
(:func:`odokit.io.logs.read_wheel_log`); and the physics check on that reading
(:mod:`odokit.core.plausibility`): each likely mistake refused in one line that names it,
no false alarm on any bundled run, the example data or the tests' synthetic runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from input_helpers import NOISE, ROBOT, assert_one_error_line, cli, refused
from odokit import DiffDrive
from odokit.core.plausibility import MotionState, check_motion
from odokit.errors import ImplausibleInputError
from odokit.io.logs import LogColumns, read_wheel_log
from odokit.io.robot_file import write_robot

N = 400  # rows: 20 s at 20 Hz


def _ticks(n: int = N) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth path's times and whole tick increments (about 0.13 m/s, turning)."""
    t = 0.05 * np.arange(1, n + 1)
    left = np.round(20 + 8 * np.sin(t / 3.0))
    right = np.round(20 - 8 * np.sin(t / 2.0))
    left[0] = right[0] = 0.0  # as cumulative counts read: nothing before the first row
    return t, left, right


def _write(path: Path, header: str, columns: list[np.ndarray], fmt: str = "%.17g") -> Path:
    rows = np.column_stack(columns)
    path.write_text(header + "\n" + "\n".join(",".join(fmt % v for v in r) for r in rows) + "\n")
    return path


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    t, left, right = _ticks()
    dl, dr = ROBOT.wheel_distances(left, right)
    robot = write_robot(tmp_path / "robot.toml", ROBOT, NOISE)
    fixes = tmp_path / "none.csv"
    fixes.write_text("t,x,y,theta,var_x,var_y,var_theta\n")
    return {
        "robot": robot,
        "fixes": fixes,
        "plain": _write(tmp_path / "plain.csv", "t,ticks_left,ticks_right", [t, left, right]),
        "stamp": _write(tmp_path / "stamp.csv", "stamp,ticks_left,ticks_right", [t, left, right]),
        "cumulative": _write(
            tmp_path / "cum.csv", "t,ticks_left,ticks_right", [t, np.cumsum(left), np.cumsum(right)]
        ),
        "distances": _write(tmp_path / "dist.csv", "t,d_left,d_right", [t, dl, dr]),
        "ms": _write(tmp_path / "ms.csv", "t,ticks_left,ticks_right", [t * 1e3, left, right]),
        "ns": _write(
            tmp_path / "ns.csv", "t,ticks_left,ticks_right", [np.round(t * 1e9), left, right]
        ),
        "fractional": _write(
            tmp_path / "frac.csv", "t,ticks_left,ticks_right", [t, left + 0.25, right - 0.5]
        ),
    }


def _dead_reckon(
    capsys: pytest.CaptureFixture[str], f: dict[str, Path], log: str, *opts: str
) -> np.ndarray:
    out = f["robot"].parent / f"dr-{log}-{len(opts)}.csv"
    code, _, err = cli(
        capsys, "dead-reckon", str(f[log]), "--robot", str(f["robot"]), "-o", str(out), *opts
    )
    assert code == 0, err
    return np.loadtxt(out, delimiter=",", skiprows=1)


def _filter(
    capsys: pytest.CaptureFixture[str], f: dict[str, Path], log: str, *opts: str
) -> np.ndarray:
    out = f["robot"].parent / f"f-{log}-{len(opts)}.csv"
    code, _, err = cli(
        capsys, "filter", str(f[log]), "--robot", str(f["robot"]), "--fixes", str(f["fixes"]),
        "-o", str(out), *opts,
    )  # fmt: skip
    assert code == 0, err
    return np.loadtxt(out, delimiter=",", skiprows=1)


def _plot(capsys: pytest.CaptureFixture[str], f: dict[str, Path], log: str, *opts: str) -> None:
    pytest.importorskip("matplotlib")
    out = f["robot"].parent / f"p-{log}-{len(opts)}.png"
    code, _, err = cli(
        capsys, "plot", "path", str(f[log]), "--robot", str(f["robot"]), "-o", str(out), *opts
    )
    assert code == 0, err
    assert out.stat().st_size > 0


READINGS = [
    ("stamp", ("--time-column", "stamp")),
    ("cumulative", ("--cumulative",)),
    ("distances", ("--distances",)),
    ("ms", ("--time-unit", "ms")),
    ("ns", ("--time-unit", "ns")),
    ("fractional", ()),
]


@pytest.mark.parametrize(("log", "opts"), READINGS)
def test_every_log_option_reads_the_same_path_in_dead_reckon_and_filter(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path], log: str, opts: tuple[str, ...]
) -> None:
    """The same log written another way, read with its option, gives the plain log's poses
    (times in s) in dead-reckon, and the filter without fixes equals dead-reckon."""
    got = _dead_reckon(capsys, files, log, *opts)
    assert np.all(np.abs(np.diff(got[:, 0]) - 0.05) < 1e-9)  # times in s whatever the unit
    if log != "fractional":
        ref = _dead_reckon(capsys, files, "plain")
        np.testing.assert_allclose(got[:, 1:], ref[:, 1:], rtol=1e-12, atol=1e-15)
    filtered = _filter(capsys, files, log, *opts)
    np.testing.assert_allclose(filtered[:, :4], got[:, :4], rtol=0, atol=1e-12)


@pytest.mark.parametrize(("log", "opts"), READINGS)
def test_every_log_option_works_in_plot(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path], log: str, opts: tuple[str, ...]
) -> None:
    _plot(capsys, files, log, *opts)


def _refusals(
    capsys: pytest.CaptureFixture[str], f: dict[str, Path], log: Path, *opts: str
) -> set[str]:
    """The one-line refusal of dead-reckon, filter and plot path, prefix removed."""
    base = ("--robot", str(f["robot"]), *opts)
    out = f["robot"].parent
    lines = {
        refused(capsys, "dead-reckon", str(log), *base, "-o", str(out / "x.csv")),
        refused(
            capsys, "filter", str(log), *base, "--fixes", str(f["fixes"]), "-o", str(out / "y.csv")
        ),
    }
    if _has_matplotlib():
        lines.add(refused(capsys, "plot", "path", str(log), *base, "-o", str(out / "z.png")))
    return lines


def _has_matplotlib() -> bool:
    import importlib.util

    return importlib.util.find_spec("matplotlib") is not None


BAD_ROWS = [
    ("time", "0.1,20,20", "row 4: time 0.1 does not increase"),
    ("value", "0.2,nan,20", "row 5"),
    ("fields", "0.2,20", "row 5 has 2 fields"),
]


@pytest.mark.parametrize(("what", "row", "expect"), BAD_ROWS)
def test_a_bad_row_has_one_number_in_every_command(
    capsys: pytest.CaptureFixture[str],
    files: dict[str, Path],
    tmp_path: Path,
    what: str,
    row: str,
    expect: str,
) -> None:
    """The row is the file's line (the header is row 1), the same in every command, and
    so are the words."""
    rows = ["0.05,20,20", "0.1,20,20", row if what == "time" else "0.15,20,20"]
    rows += [row] if what != "time" else []
    rows += [f"{0.05 * k:.2f},20,20" for k in range(5, 9)]
    log = tmp_path / f"bad-{what}.csv"
    log.write_text("t,ticks_left,ticks_right\n" + "\n".join(rows) + "\n")
    lines = _refusals(capsys, files, log)
    assert len(lines) == 1, lines
    assert expect in lines.pop()


def test_a_physics_refusal_names_the_same_row_in_every_command(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path]
) -> None:
    lines = _refusals(capsys, files, files["cumulative"])
    assert len(lines) == 1, lines
    assert "--cumulative" in lines.pop()


def test_one_gt_sigma_form_in_filter_and_validate(capsys: pytest.CaptureFixture[str]) -> None:
    from odokit.cli import build_parser

    parser = build_parser()
    for argv in (
        ["filter", "log.csv", "--robot", "r.toml", "--fixes", "f.csv", "-o", "o.csv"],
        ["validate", "--bundled", "square", "--robot", "r.toml"],
    ):
        args = parser.parse_args([*argv, "--gt-sigma", "1e-3,1e-3,2e-3"])
        assert args.gt_sigma == (1e-3, 1e-3, 2e-3)
        # the old two-number form of validate is refused by both, in one line
        assert_one_error_line(*cli(capsys, *argv, "--gt-sigma", "1e-3", "2e-3"))
        assert_one_error_line(*cli(capsys, *argv, "--gt-sigma", "0,1e-3,2e-3"))


def test_export_takes_no_no_noise(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path]
) -> None:
    """export writes the wheel noise's covariances: --no-noise, once offered and always
    refused, is gone (an unknown option)."""
    out = files["robot"].parent / "dd.yaml"
    line = refused(
        capsys,
        "export",
        "ros2-control",
        "--robot",
        str(files["robot"]),
        "-o",
        str(out),
        "--no-noise",
    )
    assert "--no-noise" in line and not out.exists()


# ------------------------------------------------------------------ the likely mistakes
def test_cumulative_counts_read_as_increments_suggest_cumulative(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path]
) -> None:
    line = refused(
        capsys, "dead-reckon", str(files["cumulative"]), "--robot", str(files["robot"]),
        "-o", str(files["robot"].parent / "a.csv"),
    )  # fmt: skip
    assert "speed" in line and "cumulative counts read as increments" in line
    assert "give --cumulative" in line and "row " in line


@pytest.mark.parametrize(("log", "unit"), [("ms", "ms"), ("ns", "ns")])
def test_times_in_ms_or_ns_suggest_the_time_unit(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path], log: str, unit: str
) -> None:
    line = refused(
        capsys, "dead-reckon", str(files[log]), "--robot", str(files["robot"]),
        "-o", str(files["robot"].parent / "a.csv"),
    )  # fmt: skip
    assert f"times in {unit}? give --time-unit {unit}" in line


def test_wheel_diameters_in_mm_are_refused_by_the_robot_file(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path], tmp_path: Path
) -> None:
    mm = tmp_path / "mm.toml"
    mm.write_text(
        "wheel_base = 0.3\nleft_diameter = 100\nright_diameter = 102\nticks_per_rev = 1000\n"
    )
    line = refused(
        capsys, "dead-reckon", str(files["plain"]), "--robot", str(mm), "--no-noise",
        "-o", str(tmp_path / "a.csv"),
    )  # fmt: skip
    assert "`left_diameter` = 100 m" in line and "written in mm? give metres (0.1)" in line
    base = tmp_path / "base.toml"
    base.write_text(
        "wheel_base = 300\nleft_diameter = 0.1\nright_diameter = 0.1\nticks_per_rev = 1000\n"
    )
    assert "`wheel_base` = 300 m" in refused(
        capsys, "dead-reckon", str(files["plain"]), "--robot", str(base), "--no-noise",
        "-o", str(tmp_path / "b.csv"),
    )  # fmt: skip


def test_a_wrong_encoder_resolution_names_ticks_per_rev(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path], tmp_path: Path
) -> None:
    coarse = tmp_path / "coarse.toml"  # 1000 ticks a turn written as 5
    write_robot(coarse, DiffDrive(0.3, 0.1, 0.102, 5.0), NOISE)
    line = refused(
        capsys, "dead-reckon", str(files["plain"]), "--robot", str(coarse),
        "-o", str(tmp_path / "a.csv"),
    )  # fmt: skip
    assert "ticks_per_rev" in line and "beyond" in line


def test_distances_not_in_metres_are_named(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path], tmp_path: Path
) -> None:
    t, left, right = _ticks()
    dl, dr = ROBOT.wheel_distances(left, right)
    mm = _write(tmp_path / "mm.csv", "t,d_left,d_right", [t, 1e3 * dl, 1e3 * dr])
    line = refused(
        capsys, "dead-reckon", str(mm), "--robot", str(files["robot"]), "--distances",
        "-o", str(tmp_path / "a.csv"),
    )  # fmt: skip
    assert "not in metres" in line


def test_fixes_outside_the_log_are_refused_naming_both_spans(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path], tmp_path: Path
) -> None:
    fixes = tmp_path / "late.csv"  # fixes stamped in ms beside a log in s
    fixes.write_text("t,x,y,theta,var_x,var_y,var_theta\n5000,0.5,0,0,1e-4,1e-4,1e-4\n")
    args = ("filter", str(files["plain"]), "--robot", str(files["robot"]), "--fixes", str(fixes))
    out = tmp_path / "f.csv"
    line = refused(capsys, *args, "-o", str(out))
    assert "fixes span 5000 to 5000 s, the log 0 to 20 s" in line
    assert "--allow-fixes-outside" in line and not out.exists()
    code, stdout, err = cli(capsys, *args, "-o", str(out), "--allow-fixes-outside")
    assert code == 0 and "0 fixes applied" in stdout, err


def test_the_robot_files_limits_bound_the_motion(
    capsys: pytest.CaptureFixture[str], files: dict[str, Path], tmp_path: Path
) -> None:
    slow = tmp_path / "slow.toml"
    slow.write_text(files["robot"].read_text() + "\n[limits]\nwheel_speed = 0.05\n")
    line = refused(
        capsys, "dead-reckon", str(files["plain"]), "--robot", str(slow),
        "-o", str(tmp_path / "a.csv"),
    )  # fmt: skip
    assert "beyond 0.05 m/s" in line
    bad = tmp_path / "bad.toml"
    bad.write_text(files["robot"].read_text() + "\n[limits]\nwheel_sped = 1\n")
    assert "unknown key(s) 'wheel_sped' in the [limits]" in refused(
        capsys, "dead-reckon", str(files["plain"]), "--robot", str(bad),
        "-o", str(tmp_path / "b.csv"),
    )  # fmt: skip


# ------------------------------------------------------------------ the check itself
@pytest.mark.parametrize("chunk_rows", [1, 7, 100_000])
def test_the_check_is_the_same_whatever_the_chunks(files: dict[str, Path], chunk_rows: int) -> None:
    cols = LogColumns()
    with pytest.raises(ImplausibleInputError) as exc:
        for _ in read_wheel_log(files["cumulative"], ROBOT, cols, chunk_rows=chunk_rows):
            pass
    ref = read_wheel_log(files["cumulative"], ROBOT, cols)
    with pytest.raises(ImplausibleInputError) as once:
        list(ref)
    assert str(exc.value).split(":")[:3] == str(once.value).split(":")[:3]
    with pytest.raises(ImplausibleInputError, match="times in ns"):
        list(read_wheel_log(files["ns"], ROBOT, cols, chunk_rows=chunk_rows))


def test_an_encoders_jitter_is_no_acceleration_alarm() -> None:
    """A 1 kHz log of one-tick jitter: speed changes of a tick a millisecond are what a
    quantised encoder does, not 300 m/s^2; a jump of 50 ticks in a millisecond is not."""
    n = 2000
    t = 1e-3 * np.arange(1, n + 1)
    ticks = (np.arange(n) % 2).astype(float)  # 0, 1, 0, 1 ...
    dl, dr = ROBOT.wheel_distances(ticks, ticks)
    check_motion(t, dl, dr, ROBOT.wheel_base)
    ticks[1001] = 50.0  # 15.7 m/s for a millisecond: below the speed bound
    dl, dr = ROBOT.wheel_distances(ticks, ticks)
    with pytest.raises(ImplausibleInputError, match="speed changes") as exc:
        check_motion(t, dl, dr, ROBOT.wheel_base)
    assert exc.value.index == 1001 and exc.value.quantity == "wheel_acceleration"


def _check_run(run: object, robot: object) -> None:
    t = np.asarray(run.t)  # type: ignore[attr-defined]
    dl, dr = robot.wheel_distances(run.ticks_left, run.ticks_right)  # type: ignore[attr-defined]
    check_motion(t[1:], dl, dr, robot.wheel_base, state=MotionState(float(t[0])))  # type: ignore[attr-defined]


def test_no_false_alarm_on_any_bundled_run() -> None:
    from odokit.io.optiodom import bundled_set_dirs, read_set

    n = 0
    for day in ("2020-12", "2020-06"):
        for d in bundled_set_dirs(None, day):
            st = read_set(d)
            for run in st.runs:
                _check_run(run, st.robot())
                n += 1
    assert n > 150


def test_no_false_alarm_on_the_example_data(tmp_path: Path) -> None:
    from odokit.io.example_data import write_example
    from odokit.io.robot_file import read_robot

    write_example(tmp_path / "ex")
    rf = read_robot(tmp_path / "ex" / "robot.toml")
    rows = sum(c.t.size for c in read_wheel_log(tmp_path / "ex" / "log.csv", rf.robot))
    assert rows > 1000


def test_no_false_alarm_on_the_tests_synthetic_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    # the synthetic runs of the calibration layer's test modules (their folder on the path:
    # this test runs alone too, before pytest has imported them)
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "calibration"))
    import test_calibration
    import test_clock
    import test_error_fit
    import test_held_out_validation as held

    rng = np.random.default_rng(1)
    for i in range(5):
        _check_run(held._synthetic_run(rng, i, offset=0.03), held.ROBOT)
    for seed in range(6):
        _check_run(test_calibration.synthetic_run(seed), test_calibration.TRUE)
        _check_run(test_calibration.synthetic_run(seed, closed=True), test_calibration.TRUE)
        _check_run(test_clock.synthetic_run(seed, 0.03, 1.0)[0], test_clock.ROBOT)
    for run in test_error_fit.synthetic_runs(test_error_fit.TRUTH, 2, seed=4):
        _check_run(run, test_error_fit.ROBOT)

"""The user's path (issue 14): units in every option's help and every printed result,
progress bars whose count ends at their total, and the figures' titles, axes and dpi."""

from __future__ import annotations

import argparse
import gzip
import io
import json
import re
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from odokit.cli import build_parser, main
from odokit.cli import dead_reckon as dead_reckon_command
from odokit.cli._inputs import Progress
from odokit.core.error_model import WheelNoise
from odokit.core.robot import DiffDrive
from odokit.io.logs import count_rows, iter_log_chunks
from odokit.io.optiodom import bundled_set_dirs
from odokit.io.robot_file import write_robot

# ------------------------------------------------------------------ 1. units in --help
UNITS = {
    "m",
    "mm",
    "s",
    "rad",
    "deg",
    "Hz",
    "m/s",
    "rad/s",
    "m^1/2",
    "m^2",
    "rad^2",
    "rad^2/s",
    "bit",
    "bits",
    "ticks/rev",
    "dimensionless",
}
# options taking a number that has no unit: a count or a seed
UNITLESS = {
    "--runs": "a number of simulated runs",
    "--partitions": "a number of parts per move",
    "--seed": "a random-number seed",
    "--workers": "a number of processes",
    "--chunk-rows": "a number of rows read at a time",
    "--window": "a number of samples per window",
    "--bag-version": "a file format version",
}


def _numeric_options() -> list[tuple[str, argparse.Action]]:
    """(command, action) of every option of every command that takes a number."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = []
    for name, p in sub.choices.items():
        for a in p._actions:
            numeric = a.type is not None and a.type is not str and a.nargs != 0
            if a.option_strings and numeric and a.help != argparse.SUPPRESS:
                out.append((name, a))
    return out


def _units(text: str) -> set[str]:
    return set(re.split(r"[\s,;:()\-]+", text)) & UNITS


def test_every_numeric_option_states_its_unit() -> None:
    options = _numeric_options()
    assert len(options) > 30  # the walk found the commands' options
    missing = [
        f"{cmd} {a.option_strings[-1]}: {a.help!r}"
        for cmd, a in options
        if a.option_strings[-1] not in UNITLESS and not _units(a.help or "")
    ]
    assert not missing, "\n".join(missing)


def test_the_unitless_allow_list_names_real_options() -> None:
    names = {a.option_strings[-1] for _, a in _numeric_options()}
    assert set(UNITLESS) <= names


@pytest.mark.parametrize(
    ("option", "unit"),
    [
        ("--wheel-base", "m"),
        ("--k-left", "m^1/2"),
        ("--gyro-density", "rad^2/s"),
        ("--speed", "m/s"),
        ("--gt-sigma", "rad"),
        ("--pose0", "rad"),
        ("--cov0-diag", "rad^2"),
        ("--counter-bits", "bit"),
    ],
)
def test_units_of_some_options(option: str, unit: str) -> None:
    helps = [a.help or "" for _, a in _numeric_options() if option in a.option_strings]
    assert helps and all(unit in _units(h) for h in helps), helps


# ------------------------------------------------------------------ 1. calibrate's table
def _square() -> str:
    return str(bundled_set_dirs("square")[0])


@pytest.mark.parametrize("method", ["umbmark", "trajectory", "noise"])
def test_calibrate_prints_a_table_with_units(
    method: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["calibrate", method, "--optiodom", _square(), "--no-progress"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"calibrate {method}" and lines[1].split() == ["quantity", "value", "unit"]
    rows = {ln[:30].strip(): ln[30:].split() for ln in lines[2:]}
    if method == "noise":
        assert rows["k_left"][-1] == rows["k_right"][-1] == "m^1/2"
        assert rows["runs"][-1] == "(count)"
    else:
        assert rows["wheel base"][-1] == "m"
        assert re.fullmatch(r"0\.\d{6}", rows["wheel base"][0])  # m, to the micrometre
    if method == "umbmark":
        assert rows["alpha (turn error)"][-1] == "rad"
        assert rows["E_max,syst before"][-1] == "mm"
        assert re.fullmatch(r"\d+\.\d", rows["E_max,syst before"][0])
    if method == "trajectory":
        assert rows["wheel base"][1] == "+-"  # with its standard deviation


def test_calibrate_json_is_unchanged(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["calibrate", "umbmark", "--optiodom", _square(), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert list(res) == [
        "wheel_base",
        "left_diameter",
        "right_diameter",
        "alpha",
        "beta",
        "e_d",
        "e_b",
        "cg_cw",
        "cg_ccw",
        "emax_before",
        "emax_after",
        "side",
    ]
    assert isinstance(res["wheel_base"], float)


def test_requirement_and_systematic_print_units(capsys: pytest.CaptureFixture[str]) -> None:
    motion = ["--wheel-base", "0.4", "--move", "3,1"]
    argv = ["requirement", *motion, "--k-left", "0.003", "--max-ellipse-95", "0.005"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert re.search(r"k_left = \S+ m\^1/2", out) and "semi-major 0.005 m" in out
    assert main(["systematic", *motion, "--wheel-base-error", "0.001"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"d pose / d wheel_base +\[.* m, .* m, .* rad\] per m", out), out


# ------------------------------------------------------------------ 2. progress bars
def _log(path: Path, n: int, *, gz: bool, blank: bool) -> Path:
    rows = [f"{0.01 * i:.2f},{10 + i % 3},{11 + i % 2}" for i in range(n)]
    if blank:  # blank rows are skipped by the reader, so not counted either
        rows[5:5] = ["", "  "]
    text = "t,ticks_left,ticks_right\n" + "\n".join(rows) + "\n"
    if gz:
        path.write_bytes(gzip.compress(text.encode()))
    else:
        path.write_text(text)
    return path


@pytest.mark.parametrize("gz", [False, True])
@pytest.mark.parametrize("blank", [False, True])
def test_log_rows_counts_what_the_reader_yields(tmp_path: Path, gz: bool, blank: bool) -> None:
    p = _log(tmp_path / ("log.csv.gz" if gz else "log.csv"), 1234, gz=gz, blank=blank)
    yielded = sum(t.shape[0] for t, _, _ in iter_log_chunks(p, chunk_rows=100))
    assert count_rows(p) == yielded == 1234


def test_log_rows_of_a_missing_file_is_none(tmp_path: Path) -> None:
    assert count_rows(tmp_path / "none.csv") is None


@pytest.mark.parametrize("gz", [False, True])
def test_dead_reckon_bar_ends_at_its_total(
    tmp_path: Path, gz: bool, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    log = _log(tmp_path / ("log.csv.gz" if gz else "log.csv"), 5000, gz=gz, blank=True)
    robot = write_robot(tmp_path / "robot.toml", DiffDrive(0.4, 0.1, 0.1, 1000), WheelNoise())
    bars: list[Progress] = []

    def shown(*args: Any, **kwargs: Any) -> Progress:
        bar = Progress(*args, **{**kwargs, "delay": 0.0, "file": io.StringIO()})
        bars.append(bar)
        return bar

    monkeypatch.setattr(dead_reckon_command, "Progress", shown)
    argv = ["dead-reckon", str(log), "--robot", str(robot), "-o", str(tmp_path / "t.csv")]
    assert main([*argv, "--progress", "--chunk-rows", "700"]) == 0, capsys.readouterr().err
    (bar,) = bars
    assert bar.bar.total == 5000 and bar.bar.n == bar.bar.total
    assert "5000 poses" in capsys.readouterr().out


def test_progress_disabled_does_nothing() -> None:
    with Progress(False, 10, unit="step", desc="x") as bar:
        bar.update(3, "a step")
    assert bar.bar is None


def test_progress_is_drawn_after_its_delay_only() -> None:
    quick, slow = io.StringIO(), io.StringIO()
    with Progress(True, 2, unit="step", desc="quick", file=quick) as bar:
        bar.update(2)
    assert quick.getvalue() == ""  # done before 2 s: nothing drawn
    with Progress(True, 2, unit="step", desc="slow", delay=0.0, file=slow, mininterval=0) as bar:
        bar.update(1, "reading")
        bar.update(1)
    assert "slow" in slow.getvalue() and "reading" in slow.getvalue()
    assert bar.bar.n == 2


@pytest.mark.parametrize("command", ["calibrate", "ros-odometry", "plot"])
def test_long_commands_take_progress(command: str) -> None:
    options = {
        name
        for a in build_parser()._actions
        if isinstance(a, argparse._SubParsersAction)
        for name in a.choices[command]._option_string_actions
    }
    assert {"--progress", "--no-progress"} <= options


# ------------------------------------------------------------------ 3. figures
@pytest.fixture(autouse=True)
def _matplotlib(request: pytest.FixtureRequest) -> None:
    if request.node.name.startswith(("test_plot", "test_report", "test_cli_traj")):
        pytest.importorskip("matplotlib")


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    return int(w), int(h)


def test_plot_writes_150_dpi(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.png"
    argv = ["plot", "montecarlo", "--wheel-base", "0.4", "--k-left", "0.003"]
    argv += ["--move", "3,1", "--runs", "50", "--partitions", "5", "-o", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    assert _png_size(out) == (7 * 150, int(5.5 * 150))  # figsize (7, 5.5) in at 150 dpi


def test_plot_held_out_is_titled_with_equal_axes() -> None:
    from odokit.plot import plot_held_out, pyplot

    plt = pyplot()
    fig, ax = plt.subplots()
    line = np.column_stack([np.linspace(0, 2, 20), np.zeros(20), np.zeros(20)])
    runs = [(line, {"nominal": line * 1.01, "calibrated": line}) for _ in range(3)]
    plot_held_out(ax, runs, title="held out")
    assert ax.get_title() == "held out"
    assert ax.get_aspect() == 1.0
    assert len(ax.get_lines()) == 9  # three runs, each truth and two paths
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["ground truth", "nominal", "calibrated"]
    colors = {ln.get_label(): ln.get_color() for ln in ax.get_lines()[1:3]}
    assert all(ln.get_color() == colors["nominal"] for ln in ax.get_lines()[1::3])
    plt.close(fig)


def test_cli_trajectories_draw_held_out_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from odokit import plot as P

    drawn: list[Any] = []
    keep = P.plot_held_out

    def spy(ax: Any, runs: Any, *, title: str | None = None) -> None:
        keep(ax, runs, title=title)
        drawn.append((ax.get_title(), len(runs), ax.get_aspect()))

    monkeypatch.setattr(P, "plot_held_out", spy)
    dirs = [str(d) for d in bundled_set_dirs("square")[:2]]
    out = tmp_path / "t.png"
    assert main(["plot", "trajectories", "--optiodom", *dirs, "-o", str(out)]) == 0
    ((title, n, aspect),) = drawn
    assert n > 0 and "held-out" in title and aspect == 1.0
    assert out.stat().st_size > 1000
    capsys.readouterr()


@pytest.fixture(scope="module")
def study() -> Any:
    from odokit.studies.real_robot import run_study

    return run_study()


def _report_figures(
    section: str, study: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> list[Any]:
    from odokit.studies import report

    figs: list[Any] = []
    monkeypatch.setattr(report, "_save", lambda fig, path: figs.append(fig))
    getattr(report, section)(tmp_path, study)
    return figs


def test_report_trajectories_show_titled_held_out_runs(
    study: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (fig,) = _report_figures("_trajectory", study, tmp_path, monkeypatch)
    (ax,) = fig.axes
    assert "Held-out runs" in ax.get_title() and ax.get_aspect() == 1.0
    truths = [ln for ln in ax.get_lines() if ln.get_color() in ("k", "black", (0, 0, 0, 1))]
    assert len(truths) == 2  # a straight line and a circle


def test_report_noise_fit_has_equal_axes(
    study: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (fig,) = _report_figures("_noise", study, tmp_path, monkeypatch)
    assert len(fig.axes) == 2
    assert all(ax.get_aspect() == 1.0 for ax in fig.axes)


def test_report_figures_are_saved_at_150_dpi() -> None:
    import inspect

    from odokit.plot import FIGURE_DPI, save_figure

    assert FIGURE_DPI == 150
    assert inspect.signature(save_figure).parameters["dpi"].default == FIGURE_DPI

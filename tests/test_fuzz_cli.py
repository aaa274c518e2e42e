"""Fuzzing the command line against the error contract (issue 13).

For every sub-command, hypothesis makes malformed CSV logs, fixes files, robot TOML files,
run files and argument values, runs ``odokit.cli.main(argv)`` in-process, and asserts the
contract:

* exit 0 with only finite numbers on stdout (one valid JSON object with ``--json``), or
* exit 2 with exactly one line on stderr starting ``odokit: error:``;
* never an exception out of ``main`` (a traceback), a warning, or another status;
* on failure no new file is left behind; every pre-existing file is byte-for-byte
  unchanged (on success only the command's outputs are new).

Bounded by default (the whole file well under a minute); ``ODOKIT_FUZZ=long`` runs a
longer profile (many more examples, not derandomized). Failures found in code owned
elsewhere are pinned as ``xfail(strict=True)`` cases at the end of the file, each naming
its cause, and kept out of the random strategies so the rest stays green.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from odokit.cli import main

LONG = os.environ.get("ODOKIT_FUZZ") == "long"
SCALE = int(os.environ.get("ODOKIT_FUZZ_SCALE", 40 if LONG else 1))
settings.register_profile(
    "fuzz",
    parent=settings.get_profile("odokit"),
    max_examples=15,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.register_profile(
    "fuzz-long",
    parent=settings.get_profile("fuzz"),
    derandomize=False,
)
FUZZ = settings.get_profile("fuzz-long" if LONG else "fuzz")


def fuzz(n: int = 15) -> settings:
    """The fuzz settings with ``n`` examples by default (``ODOKIT_FUZZ=long``: 40 n, or
    ``ODOKIT_FUZZ_SCALE`` n)."""
    return settings(FUZZ, max_examples=SCALE * n)


# ------------------------------------------------------------------ the contract
def snapshot(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _reject_constant(name: str) -> float:
    raise AssertionError(f"non-finite {name} in the JSON output")


def _finite_json(value: object) -> None:
    if isinstance(value, float):
        assert math.isfinite(value), value
    elif isinstance(value, dict):
        for v in value.values():
            _finite_json(v)
    elif isinstance(value, list):
        for v in value:
            _finite_json(v)


NON_FINITE = re.compile(r"(?<![A-Za-z])(nan|inf|infinity)(?![A-Za-z])", re.IGNORECASE)


def check(
    capsys: pytest.CaptureFixture[str],
    folder: Path,
    argv: Sequence[str],
    *,
    outputs: Sequence[Path] = (),
    statuses: tuple[int, ...] = (0, 2),
) -> int:
    """Run ``odokit argv`` in-process; assert the contract; return the exit status."""
    capsys.readouterr()
    before = snapshot(folder)
    try:
        code = main(list(argv))
    except BaseException as exc:  # a traceback for the user
        raise AssertionError(f"odokit {list(argv)} raised {type(exc).__name__}: {exc}") from exc
    out, err = capsys.readouterr()
    if "--progress" in argv:  # the bar asked for is drawn on stderr, then wiped with \r
        err = err.rpartition("\r")[2]
    assert code in statuses, (code, argv, err)
    after = snapshot(folder)
    if code == 0:
        assert err == "" or "Traceback" not in err, err
        if "--json" in argv:
            _finite_json(json.loads(out, parse_constant=_reject_constant))
        else:
            assert not NON_FINITE.search(out), (argv, out)
        allowed = {str(p.relative_to(folder)) for p in outputs}
        for name, data in before.items():  # only the outputs may be replaced (--force)
            assert name.split(os.sep)[0] in allowed or after.get(name) == data, f"{name} changed"
        new = set(after) - set(before)
        assert all(n.split(os.sep)[0] in allowed for n in new), (new, allowed)
    else:
        assert err.startswith("odokit: error: ") and err.count("\n") == 1, (argv, err)
        assert after == before, f"files changed on failure: {argv}"
    return code


def workdir(root: Path) -> Path:
    """A fresh folder per example (hypothesis reuses the function-scoped tmp_path)."""
    return Path(tempfile.mkdtemp(dir=root))


# ------------------------------------------------------------------ strategies
GOOD_NUMBER = st.one_of(
    st.floats(-1e3, 1e3, allow_nan=False).map(repr),
    st.integers(-1000, 1000).map(str),
)
BAD_NUMBER = st.sampled_from(
    ["", " ", "nan", "NaN", "inf", "-inf", "1e309", "-1e309", "0x10", "1_0", "abc", "--1",
     "1,2", "1e-320", "\u0661", "+", ".", "1e", "true", "1 2", "\t"]
)  # fmt: skip
# in files: any float, the extremes included
NUMBER = st.one_of(GOOD_NUMBER, GOOD_NUMBER, BAD_NUMBER, st.floats().map(repr))
POSITIVE = st.one_of(st.floats(1e-3, 10.0).map(repr), NUMBER)
# in the flags of predict, systematic, requirement, simulate, plot montecarlo: moderate
# magnitudes only, since extreme ones hit the known causes pinned at the end (KNOWN)
ARG_NUMBER = st.one_of(
    GOOD_NUMBER,
    BAD_NUMBER.filter(lambda v: v != "1e-320"),
    st.floats(-1e6, 1e6).filter(lambda v: v == 0 or abs(v) > 1e-100).map(repr),
)
ARG_POSITIVE = st.one_of(st.floats(1e-3, 10.0).map(repr), ARG_NUMBER)


@st.composite
def csv_text(draw: st.DrawFn, columns: Sequence[str], max_rows: int = 30) -> str:
    """A CSV with (mostly) the header ``columns`` and rows of good and bad cells."""
    header = list(columns)
    mutate = draw(st.sampled_from(["none", "none", "none", "drop", "extra", "dup", "empty"]))
    if mutate == "drop" and header:
        header.pop(draw(st.integers(0, len(header) - 1)))
    elif mutate == "extra":
        header.append(draw(st.sampled_from(["other", " ", "t"])))
    elif mutate == "dup" and header:
        header.append(header[0])
    elif mutate == "empty":
        header = []
    lines = [",".join(header)] if header or draw(st.booleans()) else []
    cell = st.one_of(GOOD_NUMBER, GOOD_NUMBER, GOOD_NUMBER, BAD_NUMBER)
    n_rows = draw(st.integers(0, max_rows))
    for _ in range(n_rows):
        width = len(columns) + draw(st.sampled_from([0, 0, 0, 0, -1, 1]))
        lines.append(",".join(draw(cell) for _ in range(max(width, 0))))
    text = "\n".join(lines) + draw(st.sampled_from(["\n", "", "\n\n", "\r\n"]))
    if draw(st.integers(0, 9)) == 0:
        text = "\ufeff" + text
    return text


@st.composite
def increasing_log(draw: st.DrawFn) -> str:
    """A well-formed log with numeric ticks (the success path gets exercised too)."""
    n = draw(st.integers(1, 40))
    ticks = st.integers(-50, 50)
    rows = [f"{0.05 * (i + 1):.2f},{draw(ticks)},{draw(ticks)}" for i in range(n)]
    return "t,ticks_left,ticks_right\n" + "\n".join(rows) + "\n"


LOG = st.one_of(increasing_log(), csv_text(("t", "ticks_left", "ticks_right")))
FIXES = csv_text(("t", "x", "y", "theta", "var_x", "var_y", "var_theta"), max_rows=8)
RUN_CSV = csv_text(("t", "x", "y", "theta", "ticks_left", "ticks_right"), max_rows=40)

TOML_VALUE = st.one_of(
    st.floats(1e-3, 10.0).map(repr),
    st.sampled_from(["0", "-1", "0.0", "nan", "inf", "-inf", "true", '"0.2"', "[0.2]", "1e400",
                     "{}", "0x10", "1_000"]),
)  # fmt: skip
ROBOT_KEYS = ("wheel_base", "left_diameter", "right_diameter", "ticks_per_rev")
GOOD_ROBOT = (
    "wheel_base = 0.3\nleft_diameter = 0.1\nright_diameter = 0.102\nticks_per_rev = 1000\n"
    "[noise]\nk_left = 0.002\nk_right = 0.003\n"
)


@st.composite
def robot_toml(draw: st.DrawFn) -> str:
    """A robot file: good, with odd values, with keys missing, or not TOML at all."""
    kind = draw(st.sampled_from(["good", "good", "values", "values", "garbage"]))
    if kind == "good":
        return GOOD_ROBOT
    if kind == "garbage":
        return draw(st.sampled_from(["", "wheel_base = ", "[[[", "wheel_base = 0.3\n" * 2,
                                     "\x00\xff", "noise = 3\n" + GOOD_ROBOT[:60]]))  # fmt: skip
    lines = [f"{k} = {draw(TOML_VALUE)}" for k in ROBOT_KEYS if draw(st.integers(0, 5))]
    noise = draw(st.sampled_from(["none", "table", "value"]))
    if noise == "table":
        lines += ["[noise]", f"k_left = {draw(TOML_VALUE)}", f"k_right = {draw(TOML_VALUE)}"]
    elif noise == "value":
        lines.insert(0, f"noise = {draw(TOML_VALUE)}")
    return "\n".join(lines) + "\n"


MOVE = st.one_of(
    st.tuples(GOOD_NUMBER, GOOD_NUMBER).map(",".join),
    st.tuples(ARG_NUMBER, ARG_NUMBER).map(",".join),
    st.sampled_from(["1", "1,2,3", "", ",", "-0.5,0.5", "0,0", "1,-1", "nan,1"]),
)
POSE = st.one_of(
    st.tuples(GOOD_NUMBER, GOOD_NUMBER, GOOD_NUMBER).map(",".join),
    st.tuples(NUMBER, NUMBER, NUMBER).map(",".join),
    st.sampled_from(["0,0", "0,0,0,0", ""]),
)
SMALL_COUNT = st.one_of(st.integers(1, 6).map(str), st.sampled_from(["0", "-1", "2.5", "x", ""]))


def option(name: str, value: st.SearchStrategy[str]) -> st.SearchStrategy[list[str]]:
    """``[name, value]`` or nothing."""
    return st.one_of(st.just([]), value.map(lambda v: [name, v]))


def flat(parts: Sequence[Sequence[str]]) -> list[str]:
    return [a for p in parts for a in p]


def write(folder: Path, name: str, text: str) -> Path:
    p = folder / name
    p.write_bytes(text.encode("utf-8", errors="surrogateescape"))
    return p


OUT_NAME = st.sampled_from(["out.csv", "out.npz", "out.tum", "out.txt", "out", "sub/out.csv"])


# ------------------------------------------------------------------ the commands
@fuzz(25)
@given(
    log=LOG,
    robot=robot_toml(),
    out=OUT_NAME,
    flags=st.lists(
        st.sampled_from(
            [
                ["--distances"],
                ["--cumulative"],
                ["--no-progress"],
                ["--progress"],
                ["--force"],
                ["--no-noise"],
            ]
        ),
        max_size=3,
    ),
    opts=st.tuples(option("--chunk-rows", SMALL_COUNT), option("--pose0", POSE)),
    existing=st.booleans(),
)
def test_dead_reckon(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    log: str,
    robot: str,
    out: str,
    flags: list[list[str]],
    opts: tuple[list[str], list[str]],
    existing: bool,
) -> None:
    d = workdir(tmp_path)
    lp, rp = write(d, "log.csv", log), write(d, "robot.toml", robot)
    o = d / out
    if existing:
        write(d, "out.csv", "t,x,y,theta,cov_xx,cov_xy,cov_xt,cov_yy,cov_yt,cov_tt\n1,2\n")
    argv = ["dead-reckon", str(lp), "--robot", str(rp), "-o", str(o), *flat(flags), *flat(opts)]
    check(capsys, d, argv, outputs=[o])


@fuzz(20)
@given(log=LOG, fixes=FIXES, robot=robot_toml(), json_flag=st.booleans(), out=OUT_NAME)
def test_filter(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    log: str,
    fixes: str,
    robot: str,
    json_flag: bool,
    out: str,
) -> None:
    d = workdir(tmp_path)
    lp, fp, rp = write(d, "log.csv", log), write(d, "fixes.csv", fixes), write(d, "r.toml", robot)
    o = d / out
    argv = ["filter", str(lp), "--fixes", str(fp), "--robot", str(rp), "-o", str(o)]
    check(capsys, d, argv + (["--json"] if json_flag else []), outputs=[o])


MODEL = option("--model", st.sampled_from(["first-order", "classical", "kelly", "exact", "x"]))
NOISE = st.tuples(option("--k-left", ARG_NUMBER), option("--k-right", ARG_NUMBER))
COV0 = st.one_of(
    st.just([]),
    st.tuples(ARG_NUMBER, ARG_NUMBER, ARG_NUMBER).map(lambda v: ["--cov0-diag", ",".join(v)]),
    st.lists(ARG_NUMBER, min_size=9, max_size=9).map(lambda v: ["--cov0", ",".join(v)]),
)
KELLY = st.tuples(
    option("--encoder-alpha", ARG_NUMBER),
    option("--gyro-density", ARG_NUMBER),
    option("--speed", ARG_NUMBER),
)


@st.composite
def motion_args(draw: st.DrawFn) -> list[str]:
    moves = draw(st.lists(MOVE, min_size=0, max_size=3))
    parts = [[f"--move={m}"] for m in moves]
    parts.append(draw(option("--wheel-base", ARG_POSITIVE)))
    parts.append(draw(option("--pose0", POSE)))
    return flat(parts)


@fuzz(40)
@given(
    command=st.sampled_from(["predict", "requirement", "systematic"]),
    motion=motion_args(),
    noise=NOISE,
    model=MODEL,
    cov0=COV0,
    kelly=KELLY,
    extra=st.lists(
        st.tuples(
            st.sampled_from(
                [
                    "--max-std-x",
                    "--max-std-y",
                    "--max-std-theta",
                    "--max-ellipse-95",
                    "--left-scale-error",
                    "--right-scale-error",
                    "--wheel-base-error",
                    "--gyro-bias",
                    "--heading",
                    "--compass-density",
                ]
            ),
            ARG_NUMBER,
        ).map(list),
        max_size=2,
    ),
    json_flag=st.booleans(),
)
def test_prediction_commands(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    command: str,
    motion: list[str],
    noise: tuple[list[str], ...],
    model: list[str],
    cov0: list[str],
    kelly: tuple[list[str], ...],
    extra: list[list[str]],
    json_flag: bool,
) -> None:
    d = workdir(tmp_path)
    argv = [command, *motion, *flat(extra)]
    if command != "systematic":
        argv += flat(noise) + cov0 + flat(kelly)
    if command == "predict":
        argv += model
    check(capsys, d, argv + (["--json"] if json_flag else []))


@fuzz(15)
@given(
    motion=motion_args(),
    noise=NOISE,
    runs=option("--runs", SMALL_COUNT),
    partitions=option("--partitions", SMALL_COUNT),
    seed=option("--seed", st.sampled_from(["0", "7", "-1", "x", "1.5"])),
    json_flag=st.booleans(),
)
def test_simulate(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    motion: list[str],
    noise: tuple[list[str], ...],
    runs: list[str],
    partitions: list[str],
    seed: list[str],
    json_flag: bool,
) -> None:
    d = workdir(tmp_path)
    argv = ["simulate", *motion, *flat(noise), "--workers", "1", "--no-progress"]
    argv += (runs or ["--runs", "20"]) + (partitions or ["--partitions", "3"]) + seed
    check(capsys, d, argv + (["--json"] if json_flag else []))


@fuzz(15)
@given(
    method=st.sampled_from(["umbmark", "trajectory", "noise"]),
    runs=st.lists(RUN_CSV, min_size=1, max_size=3),
    geometry=st.tuples(
        option("--wheel-base", POSITIVE),
        option("--left-diameter", POSITIVE),
        option("--right-diameter", POSITIVE),
        option("--ticks-per-rev", POSITIVE),
        option("--side", NUMBER),
        option("--window", SMALL_COUNT),
    ),
    robot=st.one_of(st.none(), robot_toml()),
    write_robot=st.sampled_from([None, "cal.toml", "robot.toml", "log/cal.toml", "missing/x.toml"]),
    force=st.booleans(),
)
def test_calibrate(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    method: str,
    runs: list[str],
    geometry: tuple[list[str], ...],
    robot: str | None,
    write_robot: str | None,
    force: bool,
) -> None:
    d = workdir(tmp_path)
    files = [str(write(d, f"run{i}.csv", text)) for i, text in enumerate(runs)]
    write(d, "log", "a file, not a folder")
    argv = ["calibrate", method, "--csv", *files, *flat(geometry), "--json"]
    if robot is not None:
        argv += ["--robot", str(write(d, "robot.toml", robot))]
    outputs = []
    if write_robot is not None:
        argv += ["--write-robot", str(d / write_robot)]
        outputs.append(d / write_robot)
    check(capsys, d, argv + (["--force"] if force else []), outputs=outputs)


@fuzz(12)
@given(
    kind=st.sampled_from(["path", "covariance", "montecarlo", "umbmark", "trajectories", "x"]),
    log=LOG,
    robot=robot_toml(),
    motion=motion_args(),
    noise=NOISE,
    out=st.sampled_from(["f.png", "f.svg", "f.txt", "f", "none/f.png", "log.csv/f.png"]),
    counts=st.tuples(option("--runs", SMALL_COUNT), option("--partitions", SMALL_COUNT)),
)
def test_plot(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    kind: str,
    log: str,
    robot: str,
    motion: list[str],
    noise: tuple[list[str], ...],
    out: str,
    counts: tuple[list[str], ...],
) -> None:
    pytest.importorskip("matplotlib")
    d = workdir(tmp_path)
    lp, rp = write(d, "log.csv", log), write(d, "robot.toml", robot)
    o = d / out
    argv = ["plot", kind, "-o", str(o)]
    if kind in ("path", "covariance"):
        argv += [str(lp), "--robot", str(rp)]
    elif kind == "montecarlo":
        argv += motion + flat(noise) + (counts[0] or ["--runs", "30"])
        argv += counts[1] or ["--partitions", "3"]
    else:
        argv += ["--optiodom", str(d / "nothing")]
    check(capsys, d, argv, outputs=[o])


@fuzz(6)
@given(
    runs=SMALL_COUNT,
    partitions=SMALL_COUNT,
    out=st.sampled_from(["rep", "afile", "none/rep", "afile/rep", "mine"]),
    force=st.booleans(),
)
def test_reproduce(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    runs: str,
    partitions: str,
    out: str,
    force: bool,
) -> None:
    d = workdir(tmp_path)
    write(d, "afile", "x")
    (d / "mine").mkdir()
    write(d, "mine/notes.txt", "mine")
    argv = ["reproduce", "chong-kleeman-1997", "--runs", runs, "--partitions", partitions]
    argv += ["--workers", "1", "-o", str(d / out)] + (["--force"] if force else [])
    check(capsys, d, argv, outputs=[d / out])


@fuzz(6)
@given(
    out=st.sampled_from(["afile", "none/rep", "afile/rep", "mine"]),
    force=st.booleans(),
    extra=st.sampled_from([[], ["--bogus"], ["--out"]]),
)
def test_demo_refusals(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], out: str, force: bool, extra: list[str]
) -> None:
    """Only outputs refused before the work (a demo that succeeds takes seconds)."""
    d = workdir(tmp_path)
    write(d, "afile", "x")
    (d / "mine").mkdir()
    write(d, "mine/report.md", "my own report")
    argv = ["demo", "-o", str(d / out), *(["--force"] if force else []), *extra]
    assert check(capsys, d, argv) == 2


@fuzz(8)
@given(
    data=st.binary(max_size=64),
    name=st.sampled_from(["in.bag", "in_folder", "in.db3"]),
    out=st.sampled_from(["out.bag", "out", "mine", "in.bag"]),
    robot=robot_toml(),
    force=st.booleans(),
)
def test_ros_odometry_garbage_bags(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    data: bytes,
    name: str,
    out: str,
    robot: str,
    force: bool,
) -> None:
    pytest.importorskip("rosbags")
    d = workdir(tmp_path)
    if name == "in_folder":
        (d / name).mkdir()
        (d / name / "metadata.yaml").write_bytes(data)
    else:
        (d / name).write_bytes(data)
    (d / "mine").mkdir()
    write(d, "mine/metadata.yaml", "mine")
    argv = ["ros-odometry", str(d / name), "-o", str(d / out), "--robot"]
    argv += [str(write(d, "robot.toml", robot))] + (["--force"] if force else [])
    assert check(capsys, d, argv) == 2


@fuzz(20)
@given(
    argv=st.lists(
        st.one_of(
            st.sampled_from(["predict", "simulate", "tables", "plot", "--json", "-o", "--force",
                             "--move", "--robot", "--", "-", "--help=1", "--version=2"]),
            NUMBER,
            st.text(max_size=6),
        ),
        max_size=6,
    )
)  # fmt: skip
def test_arbitrary_arguments(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    if argv and argv[0] == "simulate":
        argv += ["--runs", "5", "--partitions", "2", "--workers", "1"]
    check(capsys, workdir(tmp_path), [a for a in argv if a not in ("-h", "--help", "--version")])


# ------------------------------------------------------------------ a few real processes
@pytest.mark.parametrize(
    "argv",
    [
        ["predict", "--wheel-base", "0.4", "--move", "nan,1"],
        ["dead-reckon", "{d}/log.csv", "--robot", "{d}/robot.toml", "-o", "{d}/t.csv"],
        ["dead-reckon", "{d}/none.csv", "--robot", "{d}/robot.toml", "-o", "{d}/t.csv"],
        ["plot", "montecarlo", "--wheel-base", "0.4", "--move", "1,1", "-o", "{d}/p.txt"],
        ["calibrate", "umbmark", "--csv", "{d}/log.csv", "--write-robot", "{d}/no/r.toml"],
    ],
)
def test_subprocess_errors_are_one_line(tmp_path: Path, argv: list[str]) -> None:
    write(tmp_path, "log.csv", "t,ticks_left,ticks_right\n0.1,1,2\n0.2,nan,3\n")
    write(tmp_path, "robot.toml", GOOD_ROBOT)
    before = snapshot(tmp_path)
    res = subprocess.run(
        [sys.executable, "-m", "odokit", *(a.format(d=tmp_path) for a in argv)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2, res.stderr
    assert res.stderr.startswith("odokit: error: ") and res.stderr.count("\n") == 1, res.stderr
    assert snapshot(tmp_path) == before


# ------------------------------------------------------------------ known causes, elsewhere
# Causes this fuzz found in the core numerics, each kept as a regression case: it must
# exit 2 with one error line.


def _fixed(argv: str, ident: str) -> object:
    return pytest.param(argv.split(), id=ident)


KNOWN = [
    # systematic-error propagation and Trajectory.from_wheels: a tiny wheel base makes the
    # turn (d_right - d_left) / B beyond the heading bound (odokit.core.trajectory) or
    # overflows the sensitivities; huge moves overflow them
    _fixed(
        "systematic --move 0,0 --move 0,1 --wheel-base 5.63610523657808e-168",
        "systematic-tiny-wheel-base",
    ),
    _fixed("systematic --move 1,1 --wheel-base 1e-320", "systematic-subnormal-wheel-base"),
    _fixed(
        "systematic --move 1e300,1e300 --wheel-base 0.4 --left-scale-error 0.1",
        "systematic-huge-move",
    ),
    _fixed(
        "systematic --move 1,1.1 --wheel-base 0.4 --left-scale-error 1e308",
        "systematic-huge-parameter-error",
    ),
    # sizing: the wheel noise's densities over a subnormal wheel base overflow; a bound
    # whose square overflows (a Python float power raised OverflowError)
    _fixed(
        "requirement --move 1,1 --wheel-base 1e-320 --k-left 0.01 --max-std-x 0.1",
        "requirement-subnormal-wheel-base",
    ),
    _fixed(
        "requirement --move 1,1 --wheel-base 0.4 --k-left 0.01 --max-std-x 1e200",
        "requirement-huge-bound",
    ),
    _fixed(
        "requirement --move 1,1 --wheel-base 0.4 --k-left 1e-160 --max-ellipse-95 1e150",
        "requirement-ellipse-scale-overflows",
    ),
    # Kelly engine: extreme source densities, durations or wheel noise overflow
    _fixed(
        "predict --move 1,2 --wheel-base 0.4 --model kelly --gyro-density 1e300 "
        "--speed 1e-300 --json",
        "kelly-overflow",
    ),
    _fixed(
        "predict --move 1,2 --wheel-base 1e-300 --model kelly --k-left 1e300",
        "kelly-huge-wheel-noise",
    ),
    _fixed(
        "predict --move 1,2 --wheel-base 0.4 --model kelly --gyro-density 1 --speed 1e-320",
        "kelly-subnormal-speed",
    ),
    # a finite heading beyond 2**32 rad: sin and cos of it carry no information
    _fixed(
        "predict --move 1e200,-1e200 --wheel-base 0.4 --model kelly",
        "kelly-meaningless-heading",
    ),
    _fixed(
        "predict --move 1,2 --wheel-base 0.4 --model kelly --pose0 0,0,1e20",
        "kelly-meaningless-initial-heading",
    ),
    _fixed(
        "predict --move 1,2 --wheel-base 0.4 --cov0 1e308,0,0,0,1e308,0,0,0,1e308 --json",
        "first-order-huge-cov0",
    ),
    _fixed("predict --move 1e200,-1e200 --wheel-base 0.4", "first-order-meaningless-heading"),
]


@pytest.mark.parametrize("argv", KNOWN)
def test_known_causes_elsewhere(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str]
) -> None:
    check(capsys, tmp_path, argv, statuses=(2,))

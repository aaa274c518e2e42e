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
longer profile (many more examples, not derandomized). The checker and the strategies
are in ``fuzz_contract.py``; the causes the fuzz found are regression cases in
``test_fuzz_regressions.py``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from fuzz_contract import (
    ARG_NUMBER,
    ARG_POSITIVE,
    FIXES,
    GOOD_ROBOT,
    LOG,
    MOVE,
    NUMBER,
    OUT_NAME,
    POSE,
    POSITIVE,
    RUN_CSV,
    SMALL_COUNT,
    check,
    flat,
    fuzz,
    option,
    robot_toml,
    snapshot,
    workdir,
    write,
)
from hang_guard import HANG_GUARD_S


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
        timeout=HANG_GUARD_S,
    )
    assert res.returncode == 2, res.stderr
    assert res.stderr.startswith("odokit: error: ") and res.stderr.count("\n") == 1, res.stderr
    assert snapshot(tmp_path) == before

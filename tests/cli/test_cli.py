"""The odokit command: output, JSON keys, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from input_helpers import cli
from odokit import classical_predict, dead_reckon


def test_predict_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = cli(
        capsys,
        "predict",
        "--wheel-base",
        "0.4",
        "--k-left",
        "0.003",
        "--k-right",
        "0.002",
        "--move",
        "3,1",
        "--move",
        "-0.5,0.5",
        "--pose0",
        "1,2,0.5",
        "--cov0-diag",
        "1e-4,2e-4,3e-5",
        "--json",
    )
    assert code == 0 and err == ""
    d = json.loads(out)
    assert set(d) == {"pose", "cov", "model"} and d["model"] == "first-order"
    r = dead_reckon(
        [3, -0.5], [1, 0.5], 0.4, 0.003, 0.002, pose0=(1, 2, 0.5), cov0=np.diag([1e-4, 2e-4, 3e-5])
    )
    assert d["pose"] == r.pose.tolist() and d["cov"] == r.cov.tolist()
    assert d["pose"][2] == pytest.approx(0.5 - 5.0 + 2.5)  # accumulated, not wrapped


def test_predict_classical_and_full_cov0(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(
        capsys,
        "predict",
        "--wheel-base",
        "0.4",
        "--k-left",
        "0.01",
        "--move",
        "1,1",
        "--model",
        "classical",
        "--json",
        "--cov0",
        "1e-4,1e-5,0,1e-5,1e-4,0,0,0,1e-3",
    )
    assert code == 0
    d = json.loads(out)
    cov0 = np.array([[1e-4, 1e-5, 0], [1e-5, 1e-4, 0], [0, 0, 1e-3]])
    r = classical_predict([1.0], [1.0], 0.4, 0.01, 0.0, cov0=cov0)
    assert d["model"] == "classical" and d["cov"] == r.cov.tolist()


def test_predict_summary_as_the_paper_prints(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(
        capsys,
        "predict",
        "--wheel-base",
        "0.4",
        "--k-left",
        "0.003",
        "--k-right",
        "0.002",
        "--move",
        "3,1",
    )
    assert code == 0
    # Chong & Kleeman Table 1 (II): 3.473e-3, 6.494e-3, 0.01392; -64.81, -89.95, 50.38
    for s in ["0.0034731", "0.0064936", "0.013919", "-64.813", "-89.947", "50.382", "1.28319"]:
        assert s in out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--move", "3;1"], "--move: expected a move L,R"),
        (["--move", "3,1,2"], "--move: expected a move L,R"),
        (["--move", "nan,1"], "--move: expected finite numbers"),
        (["--move", "3,1", "--k-left", "-1"], "`k_left` to be >= 0"),
        (["--move", "3,1", "--cov0-diag", "1,1"], "--cov0-diag: expected three variances"),
        (["--move", "3,1", "--cov0", "1,2,0,0,1,0,0,0,1"], "`cov0` to be symmetric"),
        (["--move", "3,1", "--model", "magic"], "invalid choice"),
        ([], "--move"),
    ],
)
def test_bad_input_one_line_exit_2(
    capsys: pytest.CaptureFixture[str], args: list[str], match: str
) -> None:
    code, out, err = cli(capsys, "predict", "--wheel-base", "0.4", *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("odokit: error: ") and match in err


def test_zero_wheel_base(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = cli(capsys, "predict", "--wheel-base", "0", "--move", "1,1")
    assert code == 2 and "`wheel_base` to be > 0" in err


def test_tables_prints_all_tables(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "tables")
    assert code == 0
    assert "139 cells read cleanly agree" in out and "[misprint]" in out


def test_console_script_exit_status() -> None:
    p = subprocess.run(
        [sys.executable, "-m", "odokit", "predict", "--wheel-base", "0.4", "--move", "x"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 2 and p.stdout == "" and len(p.stderr.splitlines()) == 1
    assert "Traceback" not in p.stderr
    p = subprocess.run(
        [sys.executable, "-m", "odokit", "predict", "--help"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 0 and "example" in p.stdout


def test_simulate_json_matches_library(capsys: pytest.CaptureFixture[str]) -> None:
    from odokit.core.montecarlo import simulate

    code, out, err = cli(
        capsys,
        "simulate",
        "--wheel-base",
        "0.4",
        "--k-left",
        "0.003",
        "--k-right",
        "0.002",
        "--move",
        "3,1",
        "--move",
        "-0.2,0.2",
        "--runs",
        "300",
        "--partitions",
        "40",
        "--seed",
        "5",
        "--json",
        "--no-progress",
    )
    assert code == 0 and err == ""
    d = json.loads(out)
    assert set(d) == {"mean", "cov", "runs", "partitions", "seed"}
    assert (d["runs"], d["partitions"], d["seed"]) == (300, 40, 5)
    r = simulate([3, -0.2], [1, 0.2], 0.4, 0.003, 0.002, runs=300, partitions=40, seed=5)
    assert d["mean"] == r.pose.tolist() and d["cov"] == r.cov.tolist()
    assert d["mean"][2] == pytest.approx(-4.0, abs=0.1)  # accumulated, not wrapped


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--runs", "0"], "--runs: expected a whole number >= 1"),
        (["--runs", "1e4"], "--runs: expected a whole number >= 1"),
        (["--seed", "1.5"], "--seed: expected an integer seed >= 0"),
        (["--seed", "-3"], "--seed: expected an integer seed >= 0"),
        (["--partitions", "x"], "--partitions: expected a whole number"),
    ],
)
def test_simulate_bad_input(
    capsys: pytest.CaptureFixture[str], args: list[str], match: str
) -> None:
    base = {"--runs": "10", "--partitions": "10", "--seed": "1"}
    for k, v in zip(args[::2], args[1::2], strict=True):
        base[k] = v
    flat = [x for kv in base.items() for x in kv]
    code, out, err = cli(capsys, "simulate", "--wheel-base", "0.4", "--move", "1,1", *flat)
    assert code == 2 and out == "" and err.count("\n") == 1 and match in err


def test_reproduce_writes_and_refuses_to_overwrite(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out_dir = str(tmp_path / "rep")
    args = [
        "reproduce",
        "chong-kleeman-1997",
        "--runs",
        "200",
        "--partitions",
        "10",
        "-o",
        out_dir,
    ]
    code, out, _ = cli(capsys, *args)
    assert code == 0 and "wrote" in out
    md = (tmp_path / "rep" / "chong_kleeman_1997.md").read_text()
    assert "## Table 7" in md and "-0.383646" in md  # the paper's Simul cell beside ours
    lines = (tmp_path / "rep" / "chong_kleeman_1997.csv").read_text().splitlines()
    assert len(lines) == 1 + 21 * 9
    code, _, err = cli(capsys, *args)
    assert code == 2 and "exists; pass --force" in err
    code, _, _ = cli(capsys, *args, "--force")
    assert code == 0


def test_predict_kelly_wheel_only_equals_first_order(capsys: pytest.CaptureFixture[str]) -> None:
    base = [
        "predict",
        "--wheel-base",
        "0.4",
        "--k-left",
        "0.003",
        "--k-right",
        "0.002",
        "--move",
        "3,1",
        "--move",
        "1,1.2",
        "--json",
    ]
    _, a, _ = cli(capsys, *base)
    _, b, _ = cli(capsys, *base, "--model", "kelly")
    da, db = json.loads(a), json.loads(b)
    assert db["model"] == "kelly" and db["pose"] == da["pose"]
    np.testing.assert_allclose(db["cov"], da["cov"], rtol=1e-14, atol=0)


def test_predict_kelly_sources(capsys: pytest.CaptureFixture[str]) -> None:
    from odokit.core.kelly import (
        EncoderNoise,
        GyroNoise,
        Trajectory,
        propagate,
        propagate_direct,
    )

    code, out, _ = cli(
        capsys,
        "predict",
        "--wheel-base",
        "0.4",
        "--move",
        "3,1",
        "--model",
        "kelly",
        "--encoder-alpha",
        "1e-4",
        "--gyro-density",
        "1e-5",
        "--speed",
        "0.5",
        "--json",
    )
    assert code == 0
    t = Trajectory.from_wheels([3.0], [1.0], 0.4, speed=0.5)
    ref = propagate(t, EncoderNoise(1e-4) + GyroNoise(1e-5)).cov
    np.testing.assert_allclose(json.loads(out)["cov"], ref, rtol=1e-14)
    code, out, _ = cli(
        capsys,
        "predict",
        "--wheel-base",
        "0.4",
        "--move",
        "3,1",
        "--model",
        "kelly",
        "--heading",
        "direct",
        "--encoder-alpha",
        "1e-4",
        "--compass-density",
        "1e-5",
        "--speed",
        "0.5",
        "--json",
    )
    assert code == 0
    np.testing.assert_allclose(
        json.loads(out)["cov"], propagate_direct(t, 1e-4, 1e-5).cov, rtol=1e-14
    )


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--gyro-density", "1e-5"], "needs --model kelly"),
        (["--model", "kelly", "--gyro-density", "1e-5"], "need --speed V"),
        (
            ["--model", "kelly", "--heading", "direct", "--gyro-density", "1e-5", "--speed", "1"],
            "applies to --heading integrated",
        ),
        (
            ["--model", "kelly", "--compass-density", "1e-5", "--speed", "1"],
            "applies to --heading direct",
        ),
        (["--model", "kelly", "--gyro-density", "1e-5", "--speed", "-1"], "`speed` to be > 0"),
    ],
)
def test_predict_kelly_bad_input(
    capsys: pytest.CaptureFixture[str], args: list[str], match: str
) -> None:
    code, out, err = cli(capsys, "predict", "--wheel-base", "0.4", "--move", "3,1", *args)
    assert code == 2 and out == "" and err.count("\n") == 1 and match in err


def test_systematic_json(capsys: pytest.CaptureFixture[str]) -> None:
    from odokit.core.kelly import Trajectory
    from odokit.core.systematic import SystematicErrors, pose_error

    code, out, _ = cli(
        capsys,
        "systematic",
        "--wheel-base",
        "0.4",
        "--move",
        "2,2",
        "--move",
        "-0.31,0.31",
        "--left-scale-error",
        "0.002",
        "--wheel-base-error",
        "0.001",
        "--gyro-bias",
        "1e-3",
        "--speed",
        "0.5",
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    assert set(d) == {"pose_error", "sensitivity"}
    assert set(d["sensitivity"]) == {"left_scale", "right_scale", "wheel_base", "gyro_bias"}
    t = Trajectory.from_wheels([2, -0.31], [2, 0.31], 0.4, speed=0.5)
    ref = pose_error(t, SystematicErrors(0.002, 0.0, 0.001, 1e-3))[-1]
    np.testing.assert_allclose(d["pose_error"], ref, rtol=1e-14)
    code, _, err = cli(
        capsys, "systematic", "--wheel-base", "0.4", "--move", "2,2", "--gyro-bias", "1e-3"
    )
    assert code == 2 and "--gyro-bias needs --speed" in err


def test_requirement_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(
        capsys,
        "requirement",
        "--wheel-base",
        "0.4",
        "--k-left",
        "0.003",
        "--k-right",
        "0.002",
        "--move",
        "3,1",
        "--max-std-theta",
        "0.001",
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    assert set(d) == {"variance_scale", "parameters"}
    # std theta = sqrt((kL^2 |L| + kR^2 |R|) / B^2): solve for the scale by hand
    var = (0.003**2 * 3 + 0.002**2 * 1) / 0.16
    assert d["variance_scale"] == pytest.approx(0.001**2 / var, rel=1e-12)
    code, _, err = cli(
        capsys,
        "requirement",
        "--wheel-base",
        "0.4",
        "--move",
        "3,1",
        "--k-left",
        "0.001",
        "--max-std-x",
        "0.1",
        "--max-std-y",
        "0.1",
    )
    assert code == 2 and "not allowed with" in err


def _square_dirs() -> list[str]:
    from odokit.io.optiodom import bundled_set_dirs

    return [str(d) for d in bundled_set_dirs("square")]


def test_calibrate_umbmark_and_trajectory_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "calibrate", "umbmark", "--optiodom", *_square_dirs(), "--json")
    assert code == 0
    d = json.loads(out)
    assert {"wheel_base", "left_diameter", "right_diameter", "emax_before", "emax_after"} <= set(d)
    assert d["emax_before"] == pytest.approx(0.102, abs=1e-3)
    code, out, _ = cli(
        capsys, "calibrate", "trajectory", "--optiodom", *_square_dirs()[:1], "--json"
    )
    d = json.loads(out)
    assert code == 0 and {"wheel_base", "left_diameter", "right_diameter", "cov"} <= set(d)
    code, out, _ = cli(capsys, "calibrate", "noise", "--optiodom", *_square_dirs()[:2], "--json")
    d = json.loads(out)
    assert code == 0 and set(d) >= {"k_left", "k_right", "k_left_ci", "k_right_ci"}


def test_calibrate_bad_input(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, _, err = cli(capsys, "calibrate", "umbmark", "--optiodom", str(tmp_path / "none"))
    assert code == 2 and "not a folder" in err and err.count("\n") == 1
    p = tmp_path / "r.csv"
    p.write_text("t,x,y,theta,ticks_left,ticks_right\n0,0,0,0,0,0\n0.05,0.01,0,0,10,12\n")
    code, _, err = cli(capsys, "calibrate", "trajectory", "--csv", str(p))
    assert code == 2 and "plain CSV runs need --wheel-base" in err
    ivanjko = [
        d for d in __import__("odokit.io.optiodom", fromlist=["x"]).bundled_set_dirs("ivanjko")
    ][:1]
    code, _, err = cli(capsys, "calibrate", "noise", "--optiodom", str(ivanjko[0]), "--csv", "x")
    assert code == 2 and "not allowed with" in err

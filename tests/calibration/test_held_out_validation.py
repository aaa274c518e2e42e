"""odokit validate and odokit.calibration.validation: the scorer itself is honest.

On synthetic runs drawn from a known wheel-noise model, with a known clock offset and
ground-truth noise, scoring with the true model must give ~95 % of runs inside the 95 %
region and mean NEES ~3 (tolerances from the binomial / chi-square sampling error); a model
whose noise is too small must be caught. The command line is exercised on bundled runs.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from odokit.calibration.clock import ClockFit, estimate_clock
from odokit.calibration.runs import run_kind
from odokit.calibration.validation import Validation, validate
from odokit.core.error_model import WheelNoise
from odokit.core.kinematics import integrate
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

ROBOT = DiffDrive(0.2, 0.084, 0.084, 2796.8)
K = 2e-3  # m^1/2, large enough that the end heading spread is ~0.05 rad
GT = (1e-3, 1e-3, 2e-3)  # x, y (m), heading (rad)
N_RUNS = 160


@dataclass(frozen=True)
class Run:
    name: str
    t: np.ndarray
    gt: np.ndarray
    ticks_left: np.ndarray
    ticks_right: np.ndarray


def _relative(p0: np.ndarray, p: np.ndarray) -> np.ndarray:
    c, s = math.cos(p0[2]), math.sin(p0[2])
    d = p[:, :2] - p0[:2]
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], p[:, 2] - p0[2]])


def _synthetic_run(rng: np.random.Generator, i: int, offset: float) -> Run:
    """A 12 s path (moving start, turns both ways, a stop at the end), encoders reading the
    commanded wheel moves, the robot moving with eq. 4 noise; GT sampled ``offset`` s late."""
    dt, n = 0.05, 240
    t = np.arange(n + 1) * dt
    v = 0.2 * np.clip(1.2 - t[1:] / 12.0, 0.0, 1.0) + 0.05
    w = 0.8 * np.sin(2 * np.pi * t[1:] / (6.0 + i % 5))
    v[-20:] = 0.0
    w[-20:] = 0.0
    dl, dr = (v - 0.1 * w) * dt, (v + 0.1 * w) * dt
    true_l = dl + rng.normal(0.0, 1.0, n) * K * np.sqrt(np.abs(dl))
    true_r = dr + rng.normal(0.0, 1.0, n) * K * np.sqrt(np.abs(dr))
    true = integrate(true_l, true_r, ROBOT.wheel_base)
    # GT row i is the pose at encoder time t_i + offset (linear in between)
    tq = np.clip(t + offset, 0.0, t[-1])
    gt = np.column_stack([np.interp(tq, t, true[:, j]) for j in range(3)])
    gt = gt + rng.normal(0.0, 1.0, gt.shape) * np.array(GT)
    per_m = ROBOT.ticks_per_rev / (math.pi * ROBOT.left_diameter)
    return Run(f"syn-{i}", t, _relative(gt[0], gt), dl * per_m, dr * per_m)


@pytest.fixture(scope="module")
def synthetic() -> list[Run]:
    rng = np.random.default_rng(20261214)
    return [_synthetic_run(rng, i, offset=0.03) for i in range(N_RUNS)]


@pytest.fixture(scope="module")
def clocks(synthetic: list[Run]) -> list[ClockFit]:
    """The synthetic runs' clocks, estimated once: what ``validate`` estimates by default
    (``estimate_clock(run, ROBOT)``; the scores do not depend on the noise model), passed to
    the three studies below (the default path: test_clock_offset_is_estimated_and_reported)."""
    return [estimate_clock(run, ROBOT) for run in synthetic]


def _validate(runs: list[Run], clocks: list[ClockFit], k: float) -> Validation:
    n = len(runs)
    return validate(
        runs, ["run"] * n, ["g"] * n, ROBOT, WheelNoise(k, k), gt_sigma=GT, clocks=clocks
    )


@pytest.fixture(scope="module")
def true_model(synthetic: list[Run], clocks: list[ClockFit]) -> Validation:
    """The scores with the true model (two tests read them)."""
    return _validate(synthetic, clocks, K)


@pytest.mark.slow
def test_true_model_scores_honest(true_model: Validation) -> None:
    inside, mean = true_model.pooled.inside, true_model.pooled.nees_mean
    se = math.sqrt(0.95 * 0.05 / N_RUNS)  # binomial
    assert abs(inside - 0.95) <= 3 * se + 1 / N_RUNS
    assert abs(mean - 3.0) <= 3 * math.sqrt(6.0 / N_RUNS)  # chi2(3): sd sqrt(6)


@pytest.mark.slow
def test_whitened_components_near_one_for_the_true_model(true_model: Validation) -> None:
    """Each component's z**2 has mean ~1 and sd ~sqrt(2) (chi2_1; the components of one
    run are correlated, each on its own is chi2_1), so its mean over N runs lies within
    3 sqrt(2 / N) of 1."""
    tol = 3 * math.sqrt(2.0 / N_RUNS)
    for z in true_model.pooled.whitened_rms:
        assert abs(z**2 - 1.0) <= tol, true_model.pooled.whitened_rms


@pytest.mark.slow
def test_overconfident_model_is_caught(synthetic: list[Run], clocks: list[ClockFit]) -> None:
    res = _validate(synthetic, clocks, K / 3)
    inside, mean = res.pooled.inside, res.pooled.nees_mean
    assert inside < 0.8
    assert mean > 6.0


def test_clock_offset_is_estimated_and_reported(synthetic: list[Run]) -> None:
    res = validate(synthetic[:20], ["run"] * 20, ["g"] * 20, ROBOT, WheelNoise(K, K), gt_sigma=GT)
    offs = np.array([r.clock_offset for r in res.runs])
    se = np.array([r.clock_offset_se for r in res.runs])
    assert np.all(np.isfinite(se)) and np.all(se < 0.01)
    assert np.mean(np.abs(offs - 0.03) / se < 4) >= 0.9


def test_run_kind_splits_ivanjko_runs(synthetic: list[Run]) -> None:
    r = synthetic[0]
    turn = Run(
        "t",
        r.t,
        np.column_stack([r.gt[:, :2], np.linspace(0, 3.1, r.t.size)]),
        r.ticks_left,
        r.ticks_right,
    )
    assert run_kind("ivanjko", turn) == "turn"
    assert (
        run_kind("ivanjko", Run("l", r.t, np.zeros_like(r.gt), r.ticks_left, r.ticks_right))
        == "line"
    )
    assert run_kind("circular", turn) == "circular"


def test_bad_arguments_name_themselves(synthetic: list[Run]) -> None:
    with pytest.raises(OdokitInputError, match="`kinds`"):
        validate(synthetic[:2], ["run"], ["g", "g"], ROBOT, WheelNoise(K, K))
    with pytest.raises(OdokitInputError, match="`runs`"):
        validate([], [], [], ROBOT, WheelNoise(K, K))


# ----------------------------------------------------------------- the command line
def _robot_file(tmp_path, noise: bool = True) -> str:
    p = tmp_path / "robot.toml"
    text = (
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\nticks_per_rev = 2796.8\n"
    )
    if noise:
        text += "[noise]\nk_left = 0.002\nk_right = 0.002\n"
    p.write_text(text)
    return str(p)


def test_cli_validate_json_and_csv(tmp_path, capsys) -> None:
    from odokit.cli import main
    from odokit.io.outputs import VALIDATION_HEADER

    out = tmp_path / "scores.csv"
    rc = main(
        [
            "validate",
            "--bundled",
            "ivanjko",
            "--robot",
            _robot_file(tmp_path),
            "--json",
            "-o",
            str(out),
        ]
    )
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    kinds = {k["kind"]: k for k in res["kinds"]}
    assert set(kinds) == {"line", "turn"}
    assert kinds["line"]["runs"] + kinds["turn"]["runs"] == res["pooled"]["runs"] == 24
    lines = out.read_text().splitlines()
    assert lines[0] == VALIDATION_HEADER and len(lines) == 25
    # an earlier output of the same kind is replaced with --force, anything else refused
    assert (
        main(
            [
                "validate",
                "--bundled",
                "ivanjko",
                "--robot",
                _robot_file(tmp_path),
                "-o",
                str(out),
                "--force",
            ]
        )
        == 0
    )


def test_cli_validate_refusals(tmp_path, capsys) -> None:
    from odokit.cli import main

    other = tmp_path / "notes.csv"
    other.write_text("my notes\n")
    robot = _robot_file(tmp_path)
    cases = [
        ["validate", "--bundled", "turn", "--robot", robot],
        ["validate", "--bundled", "ivanjko", "--robot", robot, "--fix-every", "0"],
        ["validate", "--bundled", "ivanjko", "--robot", robot, "--gt-sigma", "0,0,0.002"],
        ["validate", "--bundled", "ivanjko", "--robot", robot, "--start-clock-sd", "-0.01"],
        ["validate", "--bundled", "ivanjko", "--robot", robot, "-o", str(other), "--force"],
        ["validate", "--bundled", "ivanjko", "--robot", _robot_file(tmp_path / "..", noise=False)],
    ]
    for argv in cases:
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("odokit"), (argv, err)
    assert other.read_text() == "my notes\n"


def test_cli_noise_fit_refuses_lines_and_turns_without_arcs(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """calibrate noise --fit runs on turns and lines: lines and turns without arcs do not
    determine the robot, so the file is refused (one line, exit 2, naming the arcs), with
    --conservative too (upper interval ends cannot stand in for a kind of motion the runs
    lack); the conservative file of runs that hold every kind: test_calibrate_robot.py."""
    from odokit.cli import main

    geometry = _robot_file(tmp_path, noise=False)
    out = tmp_path / "fitted.toml"
    argv = ["calibrate", "noise", "--bundled", "ivanjko", "--robot", geometry, "--no-progress"]
    for extra in ([], ["--conservative"]):
        assert main([*argv, "--write-robot", str(out), "--same-conditions", *extra]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "lack arcs" in err[0] and not out.exists()
        assert "--conservative cannot stand in" in err[0]
    # the repeated-runs fit groups an ivanjko set's lines and turns apart (each a path's
    # repeats); a group of both is refused: their wheel distances differ by 70 % and more
    assert main([*argv, "--fit", "repeats", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["runs"] == 24
    from odokit.calibration.noise import group_from_runs
    from odokit.io.optiodom import bundled_set_dirs, read_set

    st = read_set(bundled_set_dirs("ivanjko")[0])
    mixed = [r for r in st.runs if r.sense == "cw"]
    with pytest.raises(OdokitInputError, match="Expected `wheels` to repeat one path"):
        group_from_runs(np.zeros((len(mixed), 3)), [r.wheel_distances(ROBOT) for r in mixed], 0.2)
    # the repeated-runs fit stays available on repeats
    assert (
        main(
            [
                "calibrate",
                "noise",
                "--bundled",
                "square",
                "--robot",
                geometry,
                "--fit",
                "repeats",
                "--json",
            ]
        )
        == 0
    )
    assert set(json.loads(capsys.readouterr().out)) >= {"k_left", "k_right", "k_left_ci"}

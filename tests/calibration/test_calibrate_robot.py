"""``odokit calibrate robot`` and the identifiability decision behind it (issue 20): the
flow on bundled and synthetic runs, its refusals, ``--check``, and the noise fit on a
noise-free simulated ground truth."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_error_fit import (
    DT,
    ROBOT,
    TRUTH,
    SyntheticRun,
    integrate_many,
    path,
    synthetic_runs,
    true_wheels,
)

from odokit.calibration.error_fit import fit_error_model
from odokit.errors import UndeterminedError


def _no_standstill(runs: list) -> list:
    """The runs without their final standstill (12 samples): no GT scatter at rest."""
    return [
        replace(
            r,
            t=r.t[:-12],
            gt=r.gt[:-12],
            ticks_left=r.ticks_left[:-12],
            ticks_right=r.ticks_right[:-12],
        )
        for r in runs
    ]


def test_noise_fit_on_a_noise_free_ground_truth_gives_a_result() -> None:
    """A simulation's ground truth has no noise: with no standstill the GT variances have
    no scatter to be held up by and run to 0, where the scatter's share of the information
    was ``0 / max(v, 1e-300) ** 2``, a ZeroDivisionError (1e-300 squared underflows)."""
    truth = {**TRUTH, "gt_pos": 0.0, "gt_head": 0.0}
    for runs in (synthetic_runs(truth, 6, seed=3), _no_standstill(synthetic_runs(truth, 6, 3))):
        fit = fit_error_model(runs, ROBOT)
        for k in ("k_left", "k_right"):
            lo, hi = fit.intervals[k]
            assert lo <= fit.parameters[k] <= hi and np.isfinite(hi)
    # and with no noise at all, odometry equal to the GT: a result, zeros
    quiet = _no_standstill(synthetic_runs(dict.fromkeys(TRUTH, 0.0), 3, seed=3))
    fit = fit_error_model(quiet, ROBOT)
    assert fit.parameters["k_left"] == fit.parameters["k_right"] == 0.0


# ------------------------------------------------------------------ synthetic runs both ways
def _mirror(dl: np.ndarray, dr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return dr.copy(), dl.copy()  # the same path turning the other way


def _draw(dl, dr, truth, reps, rng):  # type: ignore[no-untyped-def]
    """``reps`` runs of the wheel path ``dl, dr`` (test_error_fit.draw_runs, any path)."""
    tl, tr = true_wheels(dl, dr, truth, reps, rng)
    true = integrate_many(tl, tr, ROBOT.wheel_base)
    sd = np.array([truth["gt_pos"]] * 2 + [truth["gt_head"]])
    m = true + rng.standard_normal(true.shape) * sd
    d = m - m[:, :1]
    c, s = np.cos(m[:, :1, 2]), np.sin(m[:, :1, 2])
    gt = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], d[..., 2]], -1)
    t = np.arange(dl.size + 1) * DT
    ticks = dl / ROBOT.left_distance_per_tick, dr / ROBOT.right_distance_per_tick
    return [SyntheticRun(t, g, *ticks) for g in gt]


SYNTHETIC = {**TRUTH, "turn_heading": 0.0, "turn_along": 2e-3}


def _runs(
    kinds: tuple[str, ...], reps: int, seed: int, truth: dict[str, float] = SYNTHETIC
) -> dict[str, list]:
    """Synthetic sets: each kind of test_error_fit.path, and its mirror image."""
    rng = np.random.default_rng(seed)
    out = {}
    for k in kinds:
        dl, dr = path(k)
        out[f"{k} a"] = _draw(dl, dr, truth, reps, rng)
        if k != "line":
            out[f"{k} b"] = _draw(*_mirror(dl, dr), truth, reps, rng)
    return out


def test_motion_content_of_the_synthetic_paths() -> None:
    """Lines, spot turns, circles and squares are told apart, each sense by itself."""
    from odokit.calibration.motions import motion_content

    expect = {
        "line": {"line"},
        "turn": {"spot_left"},
        "circle": {"arc_right"},
        "square": {"line", "spot_left"},
    }
    for kind, held in expect.items():
        dl, dr = path(kind)
        run = _draw(dl, dr, SYNTHETIC, 1, np.random.default_rng(1))[0]
        assert set(motion_content(run, ROBOT).holds()) == held, kind
        mirrored = _draw(*_mirror(dl, dr), SYNTHETIC, 1, np.random.default_rng(1))[0]
        flip = {m.replace("left", "L").replace("right", "left").replace("L", "right") for m in held}
        assert set(motion_content(mirrored, ROBOT).holds()) == flip, kind
    c = motion_content(_draw(*path("circle"), SYNTHETIC, 1, np.random.default_rng(1))[0], ROBOT)
    assert c.arc_right == pytest.approx(2 * np.pi, rel=0.05) and c.label == "arc"


@pytest.fixture(scope="module")
def synthetic() -> dict[str, tuple[dict[str, list], object]]:
    """Fits on synthetic runs of known truth: every kind both ways, and lines only."""
    out = {}
    for name, kinds in (("all", ("line", "turn", "circle")), ("lines", ("line",))):
        sets = _runs(kinds, 8, seed=5)
        runs = [r for s in sets.values() for r in s]
        out[name] = (sets, fit_error_model(runs, ROBOT))
    return out


def test_identifiability_on_synthetic_runs(synthetic) -> None:  # type: ignore[no-untyped-def]
    """Lines, circles and spot turns both ways determine the model (every predicted variance
    of the representative motions within +-100 %); lines alone do not, and the reason says
    to record arcs and turns on the spot. The check before any fit says the same."""
    from odokit.calibration.error_fit.identifiability import check_runs_suffice, judge

    sets, fit = synthetic["all"]
    runs = [r for s in sets.values() for r in s]
    ident = judge(runs, ROBOT, fit)
    assert ident.determined, ident.reason
    assert {w.motion for w in ident.widths} == {
        "line", "arc_left", "arc_right", "spot_left", "spot_right"
    }  # fmt: skip
    assert all(0 < w.half_width <= 1.0 for w in ident.widths)
    assert check_runs_suffice(runs, ROBOT).determined
    sets, fit = synthetic["lines"]
    runs = [r for s in sets.values() for r in s]
    for q in (judge(runs, ROBOT, fit), check_runs_suffice(runs, ROBOT)):
        assert not q.determined
        assert "lack arcs" in q.reason and "turns on the spot" in q.reason
        assert "record circles" in q.reason


def test_judged_on_the_motions_not_on_each_constant(synthetic) -> None:  # type: ignore[no-untyped-def]
    """A constant alone may be poorly known while what the motions depend on is known: the
    widths are of the predicted variances (their sum on a spot turn), never wider than the
    widest constant's own relative interval."""
    from odokit.calibration.error_fit.identifiability import judge

    sets, fit = synthetic["all"]
    ident = judge([r for s in sets.values() for r in s], ROBOT, fit)
    spot = next(w for w in ident.widths if w.motion == "spot_left" and w.component == "heading")
    rel = {
        k: (fit.intervals[k][1] ** 2 - fit.intervals[k][0] ** 2) / (2 * fit.parameters[k] ** 2)
        for k in ("k_left", "k_right")
    }
    assert spot.half_width < min(rel.values())
    assert set(spot.terms) == {"k_left", "k_right"}


def test_end_prediction_adds_the_systematic_term_in_relative_parameters(synthetic) -> None:  # type: ignore[no-untyped-def]
    """The between-set term enters the error fit as the relative Sigma_p (relative_cov) and
    end_prediction adds it: exactly the S Sigma_p S^T that dead_reckon(systematic=) adds
    (what the leave-one-set-out scores use)."""
    from odokit.calibration.between_sets import relative_cov
    from odokit.calibration.error_fit import end_prediction
    from odokit.calibration.runs import wheel_distances
    from odokit.core.systematic_uncertainty import SystematicUncertainty, systematic_covariance

    sets, fit = synthetic["all"]
    sigma = np.array([[4e-6, 3e-6, 1e-7], [3e-6, 5e-6, -2e-7], [1e-7, -2e-7, 0.6e-3**2]])
    u = SystematicUncertainty(("left_scale", "right_scale", "wheel_base"), sigma)
    with_term = replace(fit, calibration_cov=tuple(map(tuple, relative_cov(u, ROBOT).tolist())))
    for run in [s[0] for s in sets.values()]:
        _, plain = end_prediction(fit, run, ROBOT)
        _, cov = end_prediction(with_term, run, ROBOT)
        dl, dr = wheel_distances(run, ROBOT)
        extra = systematic_covariance(dl, dr, ROBOT.wheel_base, u)[-1]
        np.testing.assert_allclose(cov - plain, extra, rtol=1e-8, atol=1e-12 * np.abs(extra).max())
        assert extra[2, 2] > 0
    one = SystematicUncertainty(("wheel_base",), [[1e-6]])
    np.testing.assert_allclose(
        relative_cov(one, ROBOT), np.diag([0, 0, 1e-6 / ROBOT.wheel_base**2])
    )


# ------------------------------------------------------------------ the robot file's table
def test_calibration_table_round_trip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The [calibration] table is TOML that read_robot accepts and read_calibration reads
    back: nested tables, inline tables, lists, an infinite interval end, None left out."""
    from odokit.core.error_model import WheelNoise
    from odokit.io.robot_file import read_calibration, read_robot, write_robot

    table = {
        "method": 'odokit "calibrate" robot',
        "determined": False,
        "runs": 3,
        "sets": ["a", "b c"],
        "skipped": None,
        "parameters": {"k_left": {"value": 1e-3, "lo": 0.0, "hi": float("inf"), "unit": "m^1/2"}},
        "cross_validation": {"folds": 2, "all": {"runs": 3, "inside": 1.0}},
    }
    p = write_robot(tmp_path / "r.toml", ROBOT, WheelNoise(1e-3, 2e-3), calibration=table)
    assert read_robot(p).noise == WheelNoise(1e-3, 2e-3)
    back = read_calibration(p)
    assert back is not None and "skipped" not in back
    assert back["parameters"] == {"k_left": {"value": 1e-3, "lo": 0.0, "hi": float("inf"),
                                             "unit": "m^1/2"}}  # fmt: skip
    assert {k: back[k] for k in ("method", "determined", "runs", "sets")} == {
        k: table[k] for k in ("method", "determined", "runs", "sets")
    }
    assert back["cross_validation"] == table["cross_validation"]
    assert read_calibration(write_robot(tmp_path / "plain.toml", ROBOT)) is None


# ------------------------------------------------------------------ the command
def _one_line(capsys, argv: list[str]) -> str:  # type: ignore[no-untyped-def]
    from odokit.cli import main

    assert main(argv) == 2, argv
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("odokit: error:"), (argv, cap.err)
    assert cap.out == ""
    return err[0]


def test_squares_only_are_refused_with_what_to_record(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """UMBmark's squares hold lines and turns on the spot but no arc: calibrate robot (and
    calibrate noise --write-robot) refuse the file, naming the arcs and what to record;
    --check says so before any fit."""
    out = tmp_path / "robot.toml"
    err = _one_line(capsys, ["calibrate", "robot", "--bundled", "square", "-o", str(out)])
    assert "lack arcs" in err and "record circles" in err and "--conservative" in err
    assert not out.exists()
    err = _one_line(capsys, ["calibrate", "robot", "--check", "--bundled", "square"])
    assert "will not suffice" in err and "lack arcs" in err


def test_check_passes_every_december_kind(capsys) -> None:  # type: ignore[no-untyped-def]
    from odokit.cli import main

    assert main(["calibrate", "robot", "--check", "--bundled", "all"]) == 0
    out = capsys.readouterr().out
    assert "should suffice" in out and "62 runs in 15 sets" in out


def _short_csvs(folder, seed: int, truth: dict[str, float]) -> list[list[str]]:  # type: ignore[no-untyped-def]
    """Plain CSV runs that hold every kind of motion, 3 runs each way (lines, spot turns,
    circles): enough for the kinds, often too few for the predicted covariance; by
    repetition, each a recording set of one run of each kind."""
    sets: list[list[str]] = [[], [], []]
    for name, runs in _runs(("line", "turn", "circle"), 3, seed, truth).items():
        for i, r in enumerate(runs):
            p = folder / f"{name.replace(' ', '_')}_{i}.csv"
            ticks = [np.concatenate([[0.0], x]) for x in (r.ticks_left, r.ticks_right)]
            rows = np.column_stack([r.t, r.gt, *ticks])
            np.savetxt(p, rows, delimiter=",", header=CSV_HEADER, comments="", fmt="%.12g")
            sets[i].append(str(p))
    return sets


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory) -> dict[str, list[list[str]]]:  # type: ignore[no-untyped-def]
    """For calibrate robot, seed 5's runs with a noisy ground truth (3 mm, 10 mrad) in 3
    recording sets: a line's x variance known to +-135 % (seeds 1-4 and 6-8 are determined;
    the threshold is 100 %). For calibrate noise (its own fit, the geometry given, one set),
    seed 7's with test_error_fit's ground truth: +-156 % (seeds 1-6 and 8-29 determined)."""
    noisy = {**SYNTHETIC, "gt_pos": 3e-3, "gt_head": 1e-2}
    return {
        "robot": _short_csvs(tmp_path_factory.mktemp("robot"), 5, noisy),
        "noise": _short_csvs(tmp_path_factory.mktemp("noise"), 7, SYNTHETIC),
    }


CSV_HEADER = "t,x,y,theta,ticks_left,ticks_right"
GEOMETRY_FLAGS = ["--wheel-base", "0.2", "--left-diameter", "0.084", "--right-diameter",
                  "0.084", "--ticks-per-rev", "2796.8", "--no-align-clocks"]  # fmt: skip


def test_conservative_file_is_marked(short_runs, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Runs with every kind of motion whose predicted covariance is too loosely known: the
    file is refused (one line, offering --conservative); --conservative writes the upper
    interval ends, marked in the comment and the [calibration] table, cross-validated."""
    from odokit.cli import main
    from odokit.io.robot_file import read_calibration, read_robot

    out = tmp_path / "robot.toml"
    sets = [x for files in short_runs["robot"] for x in ("--csv", *files)]
    argv = ["calibrate", "robot", *sets, *GEOMETRY_FLAGS, "-o", str(out)]
    err = _one_line(capsys, [*argv, "--no-progress"])
    width = re.search(r"straight line is known to \+-(\d+) % \(95 %\), more than \+-100 %", err)
    assert width is not None and int(width.group(1)) > 100 and "record more straight lines" in err
    assert "or give --conservative" in err and not out.exists()
    assert main([*argv, "--conservative", "--json", "--no-progress"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["conservative"] is True and res["determined"] is False
    assert res["identifiability"]["fatal"] is False
    text = out.read_text()
    assert "--conservative" in text.splitlines()[0]
    table = read_calibration(out)
    assert table is not None and table["conservative"] is True and table["determined"] is False
    noise = read_robot(out).noise
    assert noise is not None
    written = [k for k, row in table["parameters"].items() if "written" in row]  # type: ignore[union-attr]
    assert {"k_left", "k_right"} <= set(written)
    for k in written:
        row = table["parameters"][k]  # type: ignore[index]
        assert row["written"] == pytest.approx(row["hi"]) == noise.parameters()[k]
        assert row["hi"] > row["value"]
    assert table["cross_validation"]["folds"] == 3  # type: ignore[index]
    assert table["between_sets"] == "from 3 sets" and read_robot(out).systematic is not None
    again = [*argv[:-2], "--conservative", "-o", str(out)]
    assert "calibrate robot --conservative" in out_text(main, again, tmp_path)


def test_conservative_noise_file_has_the_selected_terms_upper_ends(
    short_runs, tmp_path, capsys
) -> None:  # type: ignore[no-untyped-def]
    """calibrate noise --write-robot --conservative on the same runs: the upper ends of the
    intervals of the terms the selection kept (a slip term included, with its unit), marked,
    read back; refused without the flag. Without --same-conditions refused before any fit:
    the noise fit estimates no between-set term (the file would assume the calibration's
    day repeats); with it, the file's first line says so."""
    from odokit.cli import main
    from odokit.io.robot_file import read_robot

    geometry = tmp_path / "geometry.toml"
    geometry.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\nticks_per_rev = 2796.8\n"
    )
    out = tmp_path / "fitted.toml"
    files = [f for s in short_runs["noise"] for f in s]
    argv = ["calibrate", "noise", "--csv", *files, "--robot", str(geometry),
            "--no-align-clocks", "--no-progress", "--write-robot", str(out)]  # fmt: skip
    err = _one_line(capsys, [*argv, "--conservative"])
    assert "calibrate noise: not writing" in err and "would assume the calibration's day" in err
    assert "odokit calibrate robot -o FILE" in err and "--same-conditions" in err
    argv.append("--same-conditions")
    err = _one_line(capsys, argv)
    assert "calibrate noise: not writing" in err and "or give --conservative" in err
    assert main([*argv, "--json", "--conservative"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["runs"] == 15 and res["k_left_ci"][0] <= res["k_left"] <= res["k_left_ci"][1]
    params = read_robot(out).noise.parameters()  # type: ignore[union-attr]
    first = out.read_text().splitlines()[0]
    assert "--conservative" in first and "--same-conditions: no between-set term" in first
    assert params["k_left"] == pytest.approx(res["k_left_ci"][1], rel=1e-12)
    slip = [k for k in ("along", "turn_along", "turn_heading") if k in res["terms"]]
    assert slip, res["terms"]
    for k in slip:
        assert params[k] == pytest.approx(res[f"{k}_ci"][1], rel=1e-12)
        assert f"{k} = " in out.read_text()


def test_one_recording_set_is_refused_unless_same_conditions(short_runs, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Runs of one recording set (one --csv) cannot show how the geometry moves between days:
    refused at once, --check says so too; --same-conditions writes the file without a
    between-set term, marked. Each run its own set (15 --csv) but none determining the
    geometry alone: refused after the between-set step, naming the count."""
    from odokit.cli import main
    from odokit.io.robot_file import read_calibration, read_robot

    files = [f for s in short_runs["noise"] for f in s]  # test_error_fit's GT, seed 7
    out = tmp_path / "robot.toml"
    argv = ["calibrate", "robot", "--csv", *files, *GEOMETRY_FLAGS, "--no-progress"]
    err = _one_line(capsys, [*argv, "-o", str(out)])
    assert "cannot show how the geometry moves between days" in err
    assert "(1 recording set)" in err and "at least 3 recording sets" in err
    assert "--same-conditions" in err and not out.exists()
    err = _one_line(capsys, [*argv, "--check"])
    assert "will not suffice" in err and "(1 recording set)" in err
    assert main([*argv, "--check", "--same-conditions"]) == 0
    assert "should suffice" in capsys.readouterr().out
    assert main([*argv, "-o", str(out), "--same-conditions"]) == 0
    capsys.readouterr()
    assert "--same-conditions: no between-set term" in out.read_text().splitlines()[0]
    table = read_calibration(out)
    assert table is not None and table["between_sets"] == "one recording set: no between-set term"
    assert read_robot(out).systematic is None and "[systematic]" not in out.read_text()
    singles = [x for f in files for x in ("--csv", f)]
    argv = ["calibrate", "robot", *singles, *GEOMETRY_FLAGS, "--no-progress"]
    err = _one_line(capsys, [*argv, "-o", str(tmp_path / "each.toml")])
    assert "(0 of 15 recording sets determine the geometry on their own; not: " in err
    assert f"not: {files[0]}, {files[1]}, {files[2]} (+12 more))" in err
    err = _one_line(capsys, ["calibrate", "noise", "--csv", *files, *GEOMETRY_FLAGS,
                             "--same-conditions"])  # fmt: skip
    assert "--same-conditions applies to calibrate robot" in err


def test_the_library_refuses_too_few_sets_before_the_error_model(short_runs) -> None:  # type: ignore[no-untyped-def]
    """calibrate_robot refuses one recording set at once, and sets none of which determines
    the geometry right after step 3 (the between-set term), before the error model is
    fitted; same_conditions=True calibrates them."""
    from odokit.calibration.robot import MIN_SETS, calibrate_robot
    from odokit.errors import TooFewSetsError
    from odokit.io.optiodom import read_run_csv

    files = [f for s in short_runs["noise"] for f in s]
    runs = [read_run_csv(f) for f in files]
    steps: list[str] = []
    with pytest.raises(TooFewSetsError, match=r"at least 3 recording sets.*\(1 recording set\)"):
        calibrate_robot({"one": runs}, ROBOT, align_clocks=False, progress=steps.append)
    assert steps == [] and MIN_SETS == 3
    singles = {str(i): [r] for i, r in enumerate(runs)}
    with pytest.raises(TooFewSetsError) as info:
        calibrate_robot(singles, ROBOT, align_clocks=False, progress=steps.append)
    assert info.value.fatal and "0 of 15 recording sets determine the geometry" in info.value.note
    assert steps == ["trajectory calibration", "between-set uncertainty"]
    res = calibrate_robot(
        {"one": runs}, ROBOT, align_clocks=False, same_conditions=True, cross_validate=False
    )
    assert res.systematic is None and res.systematic_sets == 0


def test_two_sets_are_refused_and_a_set_given_twice_too(short_runs, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Two recording sets give a between-set term, but each fold of the leave-one-set-out
    validation would train on one set and have none: refused (3 needed), by --check too. A
    set (or a file) given twice would fake a between-set spread of zero: refused, naming it."""
    a, b, c = short_runs["noise"]  # test_error_fit's GT: --check's information suffices
    argv = ["calibrate", "robot", "--csv", *a, *b, "--csv", *c, *GEOMETRY_FLAGS, "--no-progress"]
    err = _one_line(capsys, [*argv, "--check"])
    assert "will not suffice" in err and "(2 recording sets)" in err
    err = _one_line(capsys, [*argv, "-o", str(tmp_path / "two.toml")])
    assert "(2 recording sets)" in err and "at least 3 recording sets" in err
    first = short_runs["robot"][0]
    twice = [
        "calibrate",
        "robot",
        "--csv",
        *first,
        "--csv",
        *first,
        "--csv",
        *short_runs["robot"][1],
    ]
    err = _one_line(capsys, [*twice, *GEOMETRY_FLAGS, "-o", str(tmp_path / "dup.toml")])
    assert "Expected each path in `csv` once" in err and first[0] in err
    one = str(tmp_path / ".." / Path(first[0]).relative_to(tmp_path.parent))  # the same file
    robot = tmp_path / "robot.toml"
    robot.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\n"
        "ticks_per_rev = 2796.8\n[noise]\nk_left = 0.002\nk_right = 0.002\n"
    )
    err = _one_line(capsys, ["validate", "--robot", str(robot), "--csv", first[0], one])
    assert "Expected each path in `csv` once" in err


def test_run_sources_takes_sets_of_csv_files_and_refuses_what_is_not_one() -> None:
    from odokit.errors import OdokitInputError
    from odokit.io.optiodom import RunSources, run_sources

    got = run_sources(csv=[["a.csv", "b.csv"], "c.csv"])
    assert got.file_sets == ((Path("a.csv"), Path("b.csv")), (Path("c.csv"),))
    assert got.files == (Path("a.csv"), Path("b.csv"), Path("c.csv"))
    assert run_sources(csv="a.csv").csv_sets() == ((Path("a.csv"),),)
    assert RunSources(files=(Path("x"), Path("y"))).csv_sets() == ((Path("x"),), (Path("y"),))
    for bad, expect in (
        ([[]], "csv[0]` to name at least one file"),
        ([None], "`csv` to hold paths"),
        ([["a.csv", 3]], "`csv` to hold paths"),
        (["a.csv", "./a.csv"], "each path in `csv` once"),
        (7, "`csv` to hold paths"),
    ):
        with pytest.raises(OdokitInputError, match=re.escape(expect)):
            run_sources(csv=bad)  # type: ignore[arg-type]
    with pytest.raises(OdokitInputError, match="each path in `optiodom` once"):
        run_sources(optiodom=["d", "d/"])


def test_a_term_with_no_bound_refuses_conservative_in_one_line(
    short_runs, tmp_path, capsys, monkeypatch
) -> None:  # type: ignore[no-untyped-def]
    """A robot term with no upper end (check 2, fatal): --conservative cannot stand in; the
    library's UndeterminedError becomes the command's one line, naming the file. The fit's
    decision is replaced by that case (the runs here have bounded terms)."""
    import odokit.calibration.robot as robot_module

    real = robot_module.judge

    def unbounded(*a, **k):  # type: ignore[no-untyped-def]
        q = real(*a, **k)
        return replace(q, determined=False, reason="turn_along not determined", fatal=True)

    monkeypatch.setattr(robot_module, "judge", unbounded)
    sets = [x for files in short_runs["robot"] for x in ("--csv", *files)]
    out = tmp_path / "robot.toml"
    argv = ["calibrate", "robot", *sets, *GEOMETRY_FLAGS, "-o", str(out), "--no-progress"]
    err = _one_line(capsys, [*argv, "--conservative"])
    assert f"calibrate robot: not writing {out}: Expected runs" in err
    assert "turn_along not determined" in err and not out.exists()
    err = _one_line(capsys, argv)
    assert "turn_along not determined (--conservative cannot stand in" in err
    from odokit.io.optiodom import read_run_csv

    by_set = {str(i): [read_run_csv(f) for f in fs] for i, fs in enumerate(short_runs["robot"])}
    with pytest.raises(UndeterminedError, match="turn_along not determined") as info:
        robot_module.calibrate_robot(
            by_set, ROBOT, align_clocks=False, conservative=True, cross_validate=False
        )
    assert info.value.fatal is True


def test_conservative_cannot_stand_in_for_a_missing_kind(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Squares only (UMBmark's protocol): --conservative is refused too, at once, naming the
    arcs; the library raises UndeterminedError before any fit."""
    from odokit.calibration.robot import calibrate_robot
    from odokit.errors import UndeterminedError
    from odokit.io.optiodom import bundled_set_dirs, read_set

    out = tmp_path / "robot.toml"
    argv = ["calibrate", "robot", "--bundled", "square", "-o", str(out), "--conservative"]
    err = _one_line(capsys, argv)
    assert "lack arcs" in err and "--conservative cannot stand in" in err and not out.exists()
    sets = [read_set(d) for d in bundled_set_dirs("square")]
    with pytest.raises(UndeterminedError, match=r"runs_by_set.*lack arcs"):
        calibrate_robot({s.set_id: s.runs for s in sets}, sets[0].robot(), conservative=True)


def out_text(main, argv, tmp_path) -> str:  # type: ignore[no-untyped-def]
    """The table calibrate robot prints (to a second file)."""
    import contextlib
    import io

    buf = io.StringIO()
    argv = [*argv[:-1], str(tmp_path / "again.toml"), "--no-progress"]
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return buf.getvalue()


def test_bad_input_is_one_line(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    o = str(tmp_path / "r.toml")
    cases = {
        "needs -o": ["calibrate", "robot", "--bundled", "square"],
        "-o applies": ["calibrate", "trajectory", "--bundled", "square", "-o", o],
        "--check applies": ["calibrate", "umbmark", "--bundled", "square", "--check"],
        "not --write-robot": ["calibrate", "robot", "--bundled", "square", "--write-robot", o],
        "fits nothing": ["calibrate", "robot", "--bundled", "square", "--check", "-o", o],
        "--every applies": ["calibrate", "robot", "--bundled", "all", "-o", o, "--every", "2"],
        "--conservative applies": ["calibrate", "trajectory", "--bundled", "all", "--conservative"],
        "not a folder": ["calibrate", "robot", "--optiodom", str(tmp_path / "none"), "-o", o],
    }
    for expect, argv in cases.items():
        assert expect in _one_line(capsys, argv), argv
    assert not (tmp_path / "r.toml").exists()


def test_every_december_run_writes_a_file_with_provenance(early) -> None:  # type: ignore[no-untyped-def]
    """``calibrate robot --bundled all -o robot.toml`` (run in the background by the
    README's commands, whose folder the docs' figures share, conftest.py): every December
    run determines the robot; the file records the runs, the day, the model, every
    parameter with its interval, the decision and the leave-one-set-out share inside the
    95 % region per kind."""
    import tomllib

    _, files = early["figures"].result()
    text = files["robot.toml"]
    table = tomllib.loads(text)["calibration"]
    assert table["determined"] is True and table["conservative"] is False
    assert table["runs"] == 62 and len(table["sets"]) == 15 and table["days"] == ["2020-12"]
    assert table["model"] == ["k_left", "k_right", "turn_along"]
    params = table["parameters"]
    for k in ("k_left", "k_right", "turn_along", "gt_pos", "gt_head", "tau"):
        assert params[k]["lo"] <= params[k]["value"] <= params[k]["hi"] < float("inf"), k
    assert params["wheel_base"]["sd"] > 0
    widths = table["identifiability"]
    assert widths["threshold"] == 1.0 and widths["reason"] == ""
    assert max(widths["spot_left"].values()) <= 1.0
    cv = table["cross_validation"]
    assert cv["folds"] == 15
    assert {k: cv[k]["runs"] for k in ("square", "circular", "line", "turn", "all")} == {
        "square": 16, "circular": 22, "line": 8, "turn": 16, "all": 62
    }  # fmt: skip
    # each kind's share within 3 binomial standard errors of 95 % (with the between-set
    # term, model C, the 8 lines score 6 inside: 75 %, 2.6 se below), the pooled near it
    for k in ("square", "circular", "line", "turn"):
        n = cv[k]["runs"]
        assert cv[k]["inside"] >= 0.95 - 3.0 * (0.95 * 0.05 / n) ** 0.5, k
    assert 0.90 <= cv["all"]["inside"] <= 0.99
    # the systematic parameters' uncertainty from the 15 sets, in the [systematic] table:
    # a wheel base known to 0.81 mm, most of it the variation between sets
    assert "[systematic]" in text and "sets = 15" in text
    sys_table = tomllib.loads(text)["systematic"]
    sd = [v**0.5 for v in (sys_table["cov"][i][i] for i in range(3))]
    between = [v**0.5 for v in (sys_table["between"][i][i] for i in range(3))]
    assert sys_table["parameters"] == ["left_scale", "right_scale", "wheel_base"]
    assert 0.5e-3 < sd[2] < 1.0e-3 and 0.6 * sd[2] < between[2] < sd[2]
    assert all(0 < s < 1e-3 for s in sd[:2])


def test_a_run_copied_under_another_name_and_mm_flags_are_refused(
    short_runs, tmp_path, capsys
) -> None:  # type: ignore[no-untyped-def]
    """Seen by a new user: the same run copied under another file name passed the path
    check and counted twice; --wheel-base 200 --left-diameter 84 (mm) were taken as metres."""
    import shutil

    a, b, c = short_runs["robot"]
    copy = tmp_path / "copy.csv"
    shutil.copy(a[0], copy)
    argv = ["calibrate", "robot", "--csv", *a, "--csv", *b, "--csv", *c, str(copy)]
    err = _one_line(capsys, [*argv, *GEOMETRY_FLAGS, "-o", str(tmp_path / "x.toml")])
    assert "Expected each run once in `runs_by_set`" in err and f"({copy}) equal to" in err
    mm = ["--wheel-base", "200", "--left-diameter", "0.084", "--right-diameter", "0.084",
          "--ticks-per-rev", "2796.8"]  # fmt: skip
    err = _one_line(capsys, ["calibrate", "robot", "--csv", *a, *mm, "--check"])
    assert "--wheel-base 200 m is more than 20 m: given in mm? give metres (0.2)" in err


def test_plain_csv_runs_are_scored_by_what_they_hold(short_runs, tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """validate --csv: a plain CSV run has no set kind, so its kind is what it holds (a new
    user's per-kind table had one row, "run")."""
    from odokit.cli import main

    robot = tmp_path / "robot.toml"
    robot.write_text(
        "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.084\n"
        "ticks_per_rev = 2796.8\n[noise]\nk_left = 0.008\nk_right = 0.012\n"
    )
    files = [f for s in short_runs["noise"] for f in s]
    assert main(["validate", "--csv", *files, "--robot", str(robot), "--json"]) == 0
    kinds = {k["kind"]: k["runs"] for k in json.loads(capsys.readouterr().out)["kinds"]}
    assert kinds == {"line": 3, "turn": 6, "arc": 6}


def test_the_share_inside_has_its_clopper_pearson_upper_bound() -> None:
    """KindCV.inside_upper against the binomial's own tail (brentq on binom.cdf), and the
    gate's verdict on the bundled December figures (6 of 8 lines pass, 8 of 16 would not)."""
    from scipy.optimize import brentq
    from scipy.stats import binom

    from odokit.calibration.cross_validation import HONEST_SHARE, KindCV

    for k, n in ((6, 8), (8, 16), (0, 6), (20, 22), (1, 2)):
        want = brentq(lambda p, k=k, n=n: binom.cdf(k, n, p) - 0.025, 1e-12, 1 - 1e-12)
        got = KindCV("x", n, k / n, 0.0, 3.0).inside_upper
        assert got == pytest.approx(want, rel=1e-9)
    assert KindCV("x", 16, 1.0, 0.0, 3.0).inside_upper == 1.0
    assert KindCV("line", 8, 6 / 8, 0.0, 3.0).inside_upper > HONEST_SHARE
    assert KindCV("turn", 16, 8 / 16, 0.0, 3.0).inside_upper < HONEST_SHARE


def test_a_kind_held_by_one_set_only_is_noted_not_refused(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    """Three December sets, one of each kind: the fold leaving out the circles trains without
    arcs, and the turns left out were 0 of 6 inside. A gate refused such
    files for a day; they were honest on runs they never saw (10 of 10 other December
    turns, 28 of 28 June turns): the file is written and the table says what its scores
    cannot (a note per fold, and the kind overconfident when left out)."""
    from odokit.cli import main
    from odokit.io.optiodom import bundled_set_dirs
    from odokit.io.robot_file import read_calibration

    dirs = [str(bundled_set_dirs(k)[0]) for k in ("circular", "ivanjko", "square")]
    out = tmp_path / "k3.toml"
    assert main(["calibrate", "robot", "--optiodom", *dirs, "-o", str(out), "--no-progress"]) == 0
    table = capsys.readouterr().out
    notes = [ln for ln in table.splitlines() if ln.startswith("note: ")]
    assert len(notes) == 2, table  # the fold without arcs, the turns when left out
    assert (
        f"note: the fold leaving out {Path(dirs[0]).name!r} trains on runs that lack arcs" in table
    )
    assert (
        "note: turn: 0 of 6 inside when left out (the upper end of its 95 % interval 46 %" in table
    )
    cal = read_calibration(out)
    assert cal is not None and len(cal["cross_validation"]["notes"]) == 2


def test_the_overconfident_notes_follow_the_clopper_pearson_bound() -> None:
    """calibration.gates.overconfident_notes on the figures: 0 of 6 turns (up to 46 %) and 3
    of 8 (up to 76 %) noted; the bundled December figures (lines 6 of 8, up to 97 %) not."""
    from odokit.calibration.cross_validation import CrossValidation, KindCV
    from odokit.calibration.gates import overconfident_notes

    def cv(*kinds: KindCV) -> CrossValidation:
        return CrossValidation(kinds, kinds[0], (), ())

    notes = overconfident_notes(cv(KindCV("square", 6, 1.0, 0.0, 1.0),
                                   KindCV("turn", 8, 3 / 8, 0.17, 9.0)))  # fmt: skip
    assert len(notes) == 1 and notes[0].startswith("turn: 3 of 8 inside when left out")
    assert "(the upper end of its 95 % interval 76 %, below 85 %)" in notes[0]
    assert overconfident_notes(cv(KindCV("line", 8, 0.75, 0.15, 4.19))) == ()

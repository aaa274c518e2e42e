"""The demo report: the whole story on the bundled real robot, as Markdown with PNG figures.

``odokit demo`` (and ``make demo``) writes ``odokit-report/report.md`` and its figures:
dead reckoning of a real run with its covariance; UMBmark and trajectory calibration on the
1.7 m squares; the noise-constant fit; validation on held-out runs; calibration on the
December runs validated on the June recording day; and a quick reproduction of Chong &
Kleeman's Tables 1-7.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from odokit.calibration.runs import GROUND_TRUTH_SIGMA
from odokit.calibration.umbmark import endpoint_errors
from odokit.calibration.validation import Validation
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.kinematics import integrate
from odokit.core.montecarlo import simulate
from odokit.core.stats import ground_truth_cov
from odokit.io.optiodom import OptiOdomRun, bundled_set_dirs, read_set
from odokit.io.outputs import atomic_dir, check_output
from odokit.plot import (
    FIGURE_DPI,
    plot_covariance_elements,
    plot_end_errors_with_regions,
    plot_endpoint_errors,
    plot_held_out,
    plot_path_ellipses,
    plot_simulated_endpoints,
    plot_umbmark,
    pyplot,
    save_figure,
)
from odokit.studies.held_out import HeldOutStudy, run_held_out
from odokit.studies.paper_tables import load_tables, theory_value
from odokit.studies.real_robot import RealRobotStudy, run_study

__all__ = ["write_report"]


def _save(fig: Any, path: Path) -> None:
    try:
        save_figure(fig, path, format="png", dpi=FIGURE_DPI)
    finally:
        pyplot().close(fig)


def _dead_reckoning(d: Path, study: RealRobotStudy) -> list[str]:
    """Section 1: dead reckoning with covariance on a held-out run."""
    plt = pyplot()
    robot, noise = study.trajectory.robot, study.noise
    run = read_set(bundled_set_dirs("circular")[0]).runs[0]
    dl, dr = run.wheel_distances(robot)
    r = dead_reckon(dl, dr, robot, noise=noise.model)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    plot_path_ellipses(axes[0], r.poses, r.covs, every=200, truth=run.gt)
    plot_covariance_elements(axes[1], run.t, r.covs)
    _save(fig, d / "dead_reckoning.png")
    end = run.gt[-1] - r.pose
    std = np.sqrt(np.diag(r.cov))
    return [
        "## 1. Dead reckoning with covariance (a held-out circular run)",
        "",
        f"Run `{run.name}`: {run.t[-1]:.1f} s, {np.sum(np.abs(dl + dr)) / 2:.1f} m, "
        "trajectory-calibrated parameters and fitted noise constants. End error "
        f"{np.hypot(*end[:2]) * 1e3:.1f} mm and {np.degrees(end[2]):.2f} deg against "
        f"predicted standard deviations {std[0] * 1e3:.1f} / {std[1] * 1e3:.1f} mm and "
        f"{np.degrees(std[2]):.2f} deg.",
        "",
        "![dead reckoning](dead_reckoning.png)",
        "",
    ]


def _umbmark(d: Path, study: RealRobotStudy) -> list[str]:
    """Section 2: UMBmark on the squares."""
    plt = pyplot()
    squares = [x for dd in bundled_set_dirs("square") for x in read_set(dd).runs]
    before = {
        sense: endpoint_errors([x for x in squares if x.sense == sense], study.nominal)
        for sense in ("cw", "ccw")
    }
    after = {
        sense: endpoint_errors([x for x in squares if x.sense == sense], study.umbmark.robot)
        for sense in ("cw", "ccw")
    }
    fig, ax = plt.subplots(figsize=(6, 5))
    plot_umbmark(ax, before, after)
    _save(fig, d / "umbmark.png")
    u = study.umbmark.robot
    return [
        "## 2. UMBmark on the 1.7 m squares (16 runs)",
        "",
        f"E_max,syst {study.umbmark.emax_before * 1e3:.1f} mm before, "
        f"{(study.umbmark.emax_after or 0.0) * 1e3:.1f} mm after. Calibrated: wheel base "
        f"{u.wheel_base:.5f} m, left {u.left_diameter:.6f} m, right "
        f"{u.right_diameter:.6f} m.",
        "",
        "![UMBmark](umbmark.png)",
        "",
    ]


HELD_OUT_TITLE = "Held-out runs (not calibrated on): a line and a circle"


def _paths(run: OptiOdomRun, study: RealRobotStudy) -> dict[str, np.ndarray]:
    """The run dead-reckoned with the nominal, UMBmark and trajectory-calibrated robots."""
    paths = {}
    for name, rb in (
        ("nominal", study.nominal),
        ("UMBmark", study.umbmark.robot),
        ("trajectory-calibrated", study.trajectory.robot),
    ):
        a, b = run.wheel_distances(rb)
        paths[name] = integrate(a, b, rb.wheel_base)
    return paths


def _trajectory(d: Path, study: RealRobotStudy) -> list[str]:
    """Section 3: trajectory calibration and held-out validation."""
    plt = pyplot()
    tr = study.trajectory
    tr_std = np.sqrt(np.diag(tr.cov))
    rms = study.heldout_rms
    held = [read_set(bundled_set_dirs(k)[0]).runs[0] for k in ("ivanjko", "circular")]
    fig, ax = plt.subplots(figsize=(6, 5))
    plot_held_out(ax, [(run.gt, _paths(run, study)) for run in held], title=HELD_OUT_TITLE)
    _save(fig, d / "trajectories.png")
    return [
        "## 3. Trajectory calibration and validation on held-out runs",
        "",
        "Weighted least squares over 2 s windows of the square runs: wheel base "
        f"{tr.robot.wheel_base:.5f} m (+-{tr_std[2]:.5f}), left "
        f"{tr.robot.left_diameter:.6f} m, right {tr.robot.right_diameter:.6f} m.",
        "",
        f"RMS end-point error of the {study.heldout_runs} held-out runs (circular and "
        "straight-line/turn sets):",
        "",
        "| parameters | RMS end-point error |",
        "|---|---|",
        f"| nominal | {rms['nominal'] * 1e3:.1f} mm |",
        f"| UMBmark | {rms['umbmark'] * 1e3:.1f} mm |",
        f"| trajectory calibration | {rms['trajectory'] * 1e3:.1f} mm |",
        "",
        f"Trajectory calibration beats UMBmark by {1 - rms['trajectory'] / rms['umbmark']:.0%}.",
        "",
        "![trajectories](trajectories.png)",
        "",
    ]


def _noise(d: Path, study: RealRobotStudy) -> list[str]:
    """Section 4: the noise fit."""
    plt = pyplot()
    robot, noise = study.trajectory.robot, study.noise
    one = read_set(bundled_set_dirs("square")[0])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, sense in zip(axes, ("cw", "ccw"), strict=True):
        sel = [x for x in one.runs if x.sense == sense]
        covs = [dead_reckon(*x.wheel_distances(robot), robot, noise=noise.model).cov for x in sel]
        plot_endpoint_errors(
            ax,
            endpoint_errors(sel, robot),
            np.mean(covs, axis=0) + ground_truth_cov(GROUND_TRUTH_SIGMA),
        )
        ax.set_title(f"set {one.set_id}, {sense}")
        ax.set_aspect("equal", adjustable="datalim")  # e_x and e_y, both in mm
    _save(fig, d / "noise_fit.png")
    return [
        "## 4. Noise constants (maximum likelihood, REML)",
        "",
        f"k_left = {noise.k_left:.2e} m^1/2 (95 % CI {noise.k_left_ci[0]:.2e} to "
        f"{noise.k_left_ci[1]:.2e}), k_right = {noise.k_right:.2e} m^1/2 (95 % CI "
        f"{noise.k_right_ci[0]:.2e} to {noise.k_right_ci[1]:.2e}), from {noise.runs} "
        "repeated square runs. The end headings scatter more than the wheel-noise "
        "model lets the positions scatter: slip in the turns on the spot.",
        "",
        "![noise fit](noise_fit.png)",
        "",
    ]


def _score_rows(res: Validation) -> list[str]:
    rows = []
    for k in (*res.kinds, res.pooled):
        ekf = "n/a"
        if k.ekf_nees_mean is not None and k.ekf_inside is not None:
            ekf = f"{k.ekf_inside:.0%} / {k.ekf_nees_mean:.2f}"
        rows.append(
            f"| {k.kind} | {k.runs} | {k.inside:.0%} +- {k.inside_se:.0%} | {k.nees_mean:.2f} "
            f"| {k.rms_position * 1e3:.1f} mm | {ekf} |"
        )
    return rows


def _held_out_day(d: Path, held: HeldOutStudy) -> list[str]:
    """Section 5: calibrated in December, validated on the June recording day."""
    plt = pyplot()
    res = held.held_out
    fig, axes = plt.subplots(1, len(res.kinds), figsize=(3.6 * len(res.kinds), 3.8))
    for ax, k in zip(np.atleast_1d(axes), res.kinds, strict=True):
        sel = [r for r in res.runs if r.kind == k.kind]
        plot_end_errors_with_regions(
            ax,
            [r.error for r in sel],
            [r.cov for r in sel],
            inside=[r.inside for r in sel],
            title=f"{k.kind} ({k.runs}): {k.inside:.0%} inside",
        )
    fig.tight_layout()
    _save(fig, d / "held_out_day.png")
    fit = held.fit
    terms = ", ".join(f"{n} = {v:.3g}" for n, v in fit.noise.parameters().items() if v)
    head = "| kind | runs | inside 95 % | mean NEES | RMS end error | EKF, fixes every 10 s |"
    return [
        "## 5. Honest on another day? Calibrated in December, validated in June",
        "",
        "Geometry and error model fitted on all 62 December runs (each run's clock offset "
        f"removed; forward selection on the calibration runs): {terms} (SI units). Scored on "
        f"the {res.pooled.runs} June runs of the same robot, which no fit saw (`odokit "
        "validate`); an honest covariance puts ~95 % of runs inside with mean NEES ~3.",
        "",
        head,
        "|---|---|---|---|---|---|",
        *_score_rows(res),
        "",
        "Today's two-constant model (the December squares only), for comparison:",
        "",
        head,
        "|---|---|---|---|---|---|",
        *_score_rows(held.held_out_today),
        "",
        "Each June run's end position error with its own predicted 95 % region (x, y); red: "
        "the run is outside its 95 % region in x, y and heading together. The turns on the "
        "spot are not honest: their positions are, but their headings scatter about 2.5 "
        "times more than the December runs predict (docs/validation.md).",
        "",
        "![held-out day](held_out_day.png)",
        "",
    ]


def _tables(d: Path, study: RealRobotStudy) -> list[str]:
    """Section 6: the paper's tables and a quick Monte Carlo."""
    plt = pyplot()
    cells = load_tables()
    ok = [c for c in cells if c.status == "ok"]
    worst = max(abs(theory_value(c) - c.printed) / c.last_digit for c in ok)
    sim = simulate([3.0], [1.0], 0.4, 0.01, 0.02, runs=2000, partitions=200, seed=1, workers=1)
    th = dead_reckon([3.0], [1.0], 0.4, 0.01, 0.02)
    fig, ax = plt.subplots(figsize=(6, 5))
    plot_simulated_endpoints(ax, sim.samples, th.pose, th.cov)
    ax.set_title("Table 1 (III): 2000 simulated runs")
    _save(fig, d / "montecarlo.png")
    z = (np.sqrt(np.diag(sim.cov)) - np.sqrt(np.diag(th.cov))) / sim.standard_errors()["std"]
    return [
        "## 6. Chong & Kleeman's tables",
        "",
        f"All {len(ok)} cleanly printed 'Theory' cells of Tables 1-7 recomputed: worst "
        f"difference {worst:.2f} of a unit in the last printed digit. A quick Monte "
        "Carlo of Table 1 (III) (2000 runs x 200 partitions): standard deviations "
        f"within {np.abs(z).max():.1f} standard errors of first order. The full "
        "reproduction at the paper's size: `odokit reproduce chong-kleeman-1997`.",
        "",
        "![Monte Carlo](montecarlo.png)",
        "",
    ]


def write_report(
    out: str | Path = "odokit-report",
    *,
    force: bool = False,
    note: Callable[[str], None] | None = None,
) -> Path:
    """Compute everything and write ``out/report.md`` with its PNG figures.

    The folder is checked first (:func:`odokit.io.outputs.check_output`, kind ``report``:
    ``force`` replaces only an earlier report, a folder holding nothing but what this
    function writes), built beside its target and swapped in only when complete.
    """
    target = check_output(out, kind="report", force=force)
    say = note or (lambda s: None)
    t0 = time.perf_counter()
    lines = [
        "# odokit demo report",
        "",
        "Everything below was computed by `odokit demo` from the bundled real runs "
        "(OptiOdom, MIT licence, Sousa et al. 2022) and the papers' settings.",
        "",
    ]
    say("calibrating on the real squares")
    study = run_study()
    say("calibrating on December, validating on June (about a minute)")
    held = run_held_out(today=study)  # the same study, not computed twice
    with atomic_dir(target, force=force, kind="report") as d:
        for title, section in (
            ("dead reckoning", _dead_reckoning),
            ("UMBmark figures", _umbmark),
            ("trajectory calibration", _trajectory),
            ("noise fit", _noise),
        ):
            say(title)
            lines += section(d, study)
        say("held-out day")
        lines += _held_out_day(d, held)
        say("Chong & Kleeman tables")
        lines += _tables(d, study)
        lines += [f"_Computed in {time.perf_counter() - t0:.0f} s._", ""]
        (d / "report.md").write_text("\n".join(lines))
    return target / "report.md"

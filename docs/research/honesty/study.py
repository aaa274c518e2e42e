"""Issue 12 study, end to end: clock offsets, windowed REML fit on the 1.7 m squares, model
selection, profile intervals, held-out validation (three models), optional synthetic check.

Run (from the repository root)::

    PYTHONPATH=src /work/main/.venv/bin/python research12/study.py            # main tables
    PYTHONPATH=src /work/main/.venv/bin/python research12/study.py --window 100  # sensitivity
    PYTHONPATH=src /work/main/.venv/bin/python research12/study.py --synthetic 30 --seed 1

Decisions fixed before any held-out score was computed: calibration set = all 16 runs of
the 1.7 m squares (the only squares bundled; no 0.75 m squares exist in the bundle);
windows of 300 samples (15 s), chosen on the calibration data alone because at 100 samples
the random-walk terms are not identified (their REML estimates collapse to 0); forward
selection of extra terms by a likelihood-ratio test at 5 % (boundary chi-bar-square
p-values), AIC/BIC reported alongside.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.stats import chi2

sys.path.insert(0, str(Path(__file__).resolve().parent))

import model as M  # noqa: E402

from odokit.core.dead_reckoning import dead_reckon  # noqa: E402
from odokit.core.kinematics import integrate  # noqa: E402
from odokit.io.optiodom import OptiOdomRun, bundled_set_dirs, read_set  # noqa: E402
from odokit.studies.real_robot import run_study  # noqa: E402

S_GT = np.diag([1e-3, 1e-3, 2e-3]) ** 2
CAND = ("T", "D", "E", "G", "R")  # candidate extra terms
TERM_NAME = {
    "T": "heading per radian turned",
    "D": "distance per radian turned (spot-turn displacement)",
    "E": "along-track (common-mode) per metre",
    "G": "heading per second (speed dependent)",
    "R": "per-run random parameters (diam., base)",
}


def load() -> tuple[list[OptiOdomRun], dict[str, list[tuple[str, OptiOdomRun]]]]:
    cal = [
        r for d in bundled_set_dirs("square") for r in read_set(d).runs if read_set(d).side == 1.7
    ]
    held: dict[str, list[tuple[str, OptiOdomRun]]] = {}
    for k in ("circular", "ivanjko"):
        for d in bundled_set_dirs(k):
            s = read_set(d)
            held.setdefault(k, []).extend((s.set_id, r) for r in s.runs)
    return cal, held


def chibar_p(lr: float, df: int) -> float:
    """p-value of an LR for ``df`` variance components on the boundary (mixture of
    chi2_0..chi2_df with binomial weights, Self & Liang 1987)."""
    lr = max(lr, 0.0)
    w = [math.comb(df, j) / 2**df for j in range(df + 1)]
    return float(sum(wj * (chi2.sf(lr, j) if j else float(lr <= 0)) for j, wj in enumerate(w)))


def fit_windows(cal: list[OptiOdomRun], robot0, window: int, verbose: bool = True):
    clocks = np.array(
        [(c.tau, c.rate, c.t_mid) for c in (M.estimate_clock_offset(r, robot0) for r in cal)]
    )
    win = M.build_windows(cal, robot0, clocks, window)
    for _ in range(3):  # relinearize at the updated parameters and clocks
        f = M.fit(win, M.Spec.from_terms("WN"))
        win = M.relinearize(cal, win, f.beta, window)
    return win


def select(win: M.Windows) -> tuple[str, list[tuple], dict[str, M.Fit]]:
    fits: dict[str, M.Fit] = {}

    def get(terms: str) -> M.Fit:
        if terms not in fits:
            start = {}
            for f in fits.values():
                start.update(f.sd)
            fits[terms] = M.fit(win, M.Spec.from_terms(terms), start)
        return fits[terms]

    rows = []
    base_sym, base = get("SN"), get("WN")
    lr = base_sym.deviance - base.deviance
    rows.append(
        (
            "k_left = k_right (SN) vs free (WN)",
            "SN",
            base_sym.deviance,
            base_sym.n_params,
            base_sym.aic,
            base_sym.bic,
            -lr,
            chi2.sf(max(lr, 0), 1),
        )
    )
    current = "WN"
    rows.append(
        (
            "base: wheel noise + GT noise",
            "WN",
            base.deviance,
            base.n_params,
            base.aic,
            base.bic,
            0.0,
            float("nan"),
        )
    )
    remaining = list(CAND)
    while remaining:
        trial = []
        for t in remaining:
            f = get(current + t)
            lr = fits[current].deviance - f.deviance
            df = f.n_params - fits[current].n_params
            p = chibar_p(lr, df)
            trial.append((p, t, lr, f))
            rows.append(
                (
                    f"{current} + {t} ({TERM_NAME[t]})",
                    current + t,
                    f.deviance,
                    f.n_params,
                    f.aic,
                    f.bic,
                    lr,
                    p,
                )
            )
        p, t, lr, f = min(trial, key=lambda z: z[0])
        if p >= 0.05:
            break
        current += t
        remaining.remove(t)
    return current, rows, fits


def end_gt_cov(e_ref: np.ndarray, sd: dict[str, float]) -> np.ndarray:
    """The fitted ground-truth noise of an end pose given relative to the start (window 0..N)."""
    up, uh = M.gt_noise_units(e_ref[None])
    return sd.get("gt_pos", 0.0) ** 2 * up[0] + sd.get("gt_head", 0.0) ** 2 * uh[0]


def score(held, models) -> dict[str, dict[str, list[float]]]:
    """NEES of every held-out run's end pose under every model; keyed by model then group."""
    out: dict[str, dict[str, list[float]]] = {m: {} for m in models}
    for kind, runs in held.items():
        for set_id, run in runs:
            for name, fn in models.items():
                v = fn(run)
                for g in (kind, f"{kind}/{set_id}", "all"):
                    out[name].setdefault(g, []).append(v)
    return out


def table(res, order) -> None:
    groups = list(next(iter(res.values())).keys())
    groups = sorted(groups, key=lambda g: (g == "all", g.split("/")[0], "/" in g, g))
    head = f"{'group':<24}{'n':>4}" + "".join(f"{m:>28}" for m in order)
    print(head)
    print(f"{'':<28}" + "".join(f"{'inside95 +-se   meanNEES':>28}" for _ in order))
    for g in groups:
        n = len(res[order[0]][g])
        cells = []
        for m in order:
            v = np.array(res[m][g])
            p = float(np.mean(v <= M.CHI2_3_95))
            se = math.sqrt(p * (1 - p) / n)
            cells.append(f"{100 * p:5.0f}% +-{100 * se:3.0f}  {v.mean():9.2f}")
        print(f"{g:<24}{n:>4}" + "".join(f"{c:>28}" for c in cells))


def synthetic(
    cal, robot, sel_fit: M.Fit, win0: M.Windows, window: int, n_sets: int, seed: int
) -> None:
    """Simulate the selected model on the calibration paths, refit, check interval coverage."""
    rng = np.random.default_rng(seed)
    sd = sel_fit.sd
    lever = sel_fit.beta[3:5]
    names = [n for n in sel_fit.spec.free]
    hits = {n: 0 for n in names}
    lever_hits = 0
    t0 = time.time()
    for k in range(n_sets):
        runs = []
        for i, r in enumerate(cal):
            dl, dr = r.wheel_distances(robot)
            kl = sd.get("k_left", 0.0) or sd.get("k_sym", 0.0)
            kr = sd.get("k_right", 0.0) or sd.get("k_sym", 0.0)
            tl = dl + rng.normal(0, 1, dl.size) * kl * np.sqrt(np.abs(dl))
            tr = dr + rng.normal(0, 1, dr.size) * kr * np.sqrt(np.abs(dr))
            ds, dth = 0.5 * (tl + tr), (tr - tl) / robot.wheel_base
            if sd.get("turn", 0.0):
                dth = dth + rng.normal(0, 1, dth.size) * sd["turn"] * np.sqrt(np.abs(dth))
            if sd.get("along", 0.0):
                ds = ds + rng.normal(0, 1, ds.size) * sd["along"] * np.sqrt(np.abs(ds))
            true = integrate(ds - 0.5 * dth, ds + 0.5 * dth, 1.0)
            # marker at the lever arm, clock as fitted for this run, white noise
            c, s = np.cos(true[:, 2]), np.sin(true[:, 2])
            mk = true.copy()
            mk[:, 0] += (c - 1) * lever[0] - s * lever[1]
            mk[:, 1] += s * lever[0] + (c - 1) * lever[1]
            tau, rate, tc = win0.taus[i]
            shift = tau + rate * (r.t - tc)
            obs = np.stack([np.interp(r.t - shift, r.t, mk[:, j]) for j in range(3)], 1)
            obs[:, :2] += rng.normal(0, sd.get("gt_pos", 0.0), (r.t.size, 2))
            obs[:, 2] += rng.normal(0, sd.get("gt_head", 0.0), r.t.size)
            obs -= obs[0]  # relative to the (noisy) start, as the real data
            c0, s0 = math.cos(-(obs[0, 2])), math.sin(-(obs[0, 2]))
            runs.append(OptiOdomRun(r.name, r.t, obs, r.ticks_left, r.ticks_right))
        w = fit_windows(runs, robot, window, verbose=False)
        f = M.fit(w, sel_fit.spec, sd)
        ci = M.profile_intervals(w, f)
        for n in names:
            hits[n] += ci[n][0] <= sd[n] <= ci[n][1]
        d = f.beta[3:5] - lever
        cl = f.beta_cov[3:5, 3:5]
        lever_hits += float(d @ np.linalg.solve(cl, d)) <= chi2.ppf(0.95, 2)
        print(
            f"  set {k + 1}/{n_sets}: "
            + ", ".join(f"{n} {f.sd[n]:.3g} [{ci[n][0]:.3g}, {ci[n][1]:.3g}]" for n in names)
            + f"  ({time.time() - t0:.0f} s)",
            flush=True,
        )
    print("\nSynthetic coverage of the 95 % profile intervals (truth = fitted values):")
    for n in names:
        p = hits[n] / n_sets
        print(
            f"  {n:<12} true {sd[n]:.4g}: {hits[n]}/{n_sets} = {100 * p:.0f}% +- {100 * math.sqrt(p * (1 - p) / n_sets):.0f}"
        )
    p = lever_hits / n_sets
    print(f"  lever arm (2-D Wald ellipse): {lever_hits}/{n_sets} = {100 * p:.0f}%")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--window", type=int, default=300)
    ap.add_argument("--synthetic", type=int, default=0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-profiles", action="store_true")
    args = ap.parse_args()
    t0 = time.time()
    np.set_printoptions(precision=4, suppress=True)
    cal, held = load()
    today = run_study()
    robot0 = today.trajectory.robot
    print(
        f"Calibration: {len(cal)} runs of the 1.7 m squares; held-out: "
        + ", ".join(f"{k} {len(v)}" for k, v in held.items())
    )

    # ---------------- 1. clock offsets, all runs
    print("\n== 1. Clock offsets (gt(t) = odometry(t - tau - rate (t - t_mid)); rates x1e-3) ==")
    allruns = [("square", r) for r in cal] + [(k, r) for k, v in held.items() for _, r in v]
    offs = [(k, r.name, M.estimate_clock_offset(r, robot0)) for k, r in allruns]
    for kind in ("square", "circular", "ivanjko"):
        v = [c for k, _, c in offs if k == kind]
        tau = np.array([c.tau for c in v])
        rate = np.array([c.rate for c in v]) * 1e3
        half = np.array([c.second - c.first for c in v])
        print(
            f"  {kind:<9} n={len(v):2d} tau mean {tau.mean():+.3f} sd {tau.std(ddof=1):.3f} range [{tau.min():+.3f}, {tau.max():+.3f}] s; "
            f"rate mean {rate.mean():+.2f} range [{rate.min():+.2f}, {rate.max():+.2f}]; second-first half {half.mean():+.3f} s; median se {np.median([c.se for c in v]):.3f} s"
        )
    print("  per run (tau s, se s, rate x1e-3, first-half, second-half):")
    for k, name, c in offs:
        print(
            f"    {k:<9}{name:<22}{c.tau:+.3f} {c.se:.3f} {1e3 * c.rate:+.2f} {c.first:+.3f} {c.second:+.3f}"
        )

    # ---------------- 2-3. windowed fit and selection
    print(
        f"\n== 2-3. Windowed REML fit on the squares (window {args.window} samples = {args.window * M.DT:.0f} s, one skipped) =="
    )
    win = fit_windows(cal, robot0, args.window)
    print(
        f"  {win.r.shape[0]} windows, {win.r.size} residuals, {win.x.shape[2]} fixed effects (3 parameters, 2 lever arm, 2 clock per run)"
    )
    sel, rows, fits = select(win)
    print(f"  {'model':<60}{'-2logL_R':>10}{'k':>3}{'AIC':>10}{'BIC':>10}{'LR':>8}{'p':>8}")
    for desc, _, dev, k, aic, bic, lr, p in rows:
        print(f"  {desc:<60}{dev:10.2f}{k:3d}{aic:10.2f}{bic:10.2f}{lr:8.2f}{p:8.3f}")
    best = fits[sel]
    print(f"  selected: {sel}")
    lever = best.beta[3:5]
    bc = best.beta_cov
    robot = M.perturbed(win.robot, np.zeros(3))
    delta_total = np.array(
        [
            robot.left_diameter / robot0.left_diameter - 1,
            robot.right_diameter / robot0.right_diameter - 1,
            robot.wheel_base / robot0.wheel_base - 1,
        ]
    )
    print(
        f"  robot: D_L {robot.left_diameter:.6f} D_R {robot.right_diameter:.6f} B {robot.wheel_base:.6f} m "
        f"(relative to today's calibration: {np.array2string(1e3 * delta_total, precision=3)} x1e-3; residual GLS step {np.array2string(1e3 * best.beta[:3], precision=3)} x1e-3, se {np.array2string(1e3 * np.sqrt(np.diag(bc)[:3]), precision=3)})"
    )
    print(
        f"  lever arm l = ({1e3 * lever[0]:.2f} +- {1e3 * math.sqrt(bc[3, 3]):.2f}, {1e3 * lever[1]:.2f} +- {1e3 * math.sqrt(bc[4, 4]):.2f}) mm"
    )
    print(
        "  refined clocks of calibration runs (tau s / rate x1e-3):",
        ", ".join(f"{t:+.3f}/{1e3 * rr:+.2f}" for t, rr, _ in win.taus),
    )
    if not args.no_profiles:
        ci = M.profile_intervals(win, best)
        print("  fitted standard deviations with 95 % profile intervals:")
        units = {
            "k_left": "m^1/2",
            "k_right": "m^1/2",
            "k_sym": "m^1/2",
            "gt_pos": "m",
            "gt_head": "rad",
            "turn": "rad^1/2",
            "turn_disp": "m/rad^1/2",
            "along": "m^1/2",
            "per_time": "rad/s^1/2",
            "re_diameter": "",
            "re_base": "",
        }
        for n in best.spec.free:
            print(
                f"    {n:<12}{best.sd[n]:.3e}  [{ci[n][0]:.3e}, {ci[n][1]:.3e}] {units.get(n, '')}"
            )
    cfit = M.fit(win, M.Spec.from_terms("CN"))
    print(
        f"  constant-diagonal model: q_pos {cfit.sd['cd_pos'] ** 2:.3e} m^2/s, q_head {cfit.sd['cd_head'] ** 2:.3e} rad^2/s, GT {cfit.sd['gt_pos']:.2e} m {cfit.sd['gt_head']:.2e} rad; -2logL_R {cfit.deviance:.2f} (AIC {cfit.aic:.2f})"
    )

    # ---------------- 4. held-out
    print(
        "\n== 4. Held-out end poses: inside the 95 % region (chi2_3 7.815) +- binomial se, mean NEES =="
    )
    k_today = (today.noise.k_left, today.noise.k_right)
    bc5 = bc[:5, :5]

    def m_today(run):
        dl, dr = run.wheel_distances(robot0)
        res = dead_reckon(dl, dr, robot0.wheel_base, *k_today, engine="numpy")
        e = run.gt[-1] - res.pose
        e[2] = (e[2] + math.pi) % (2 * math.pi) - math.pi
        return M.nees(e, res.cov, S_GT)

    def m_mine(run):
        return M.nees(
            M.end_error(run, robot, lever), M.predict_end_covariance(run, robot, best.sd, bc5), S_GT
        )

    def m_mine_gt(run):
        p = M.predict_end_covariance(run, robot, best.sd, bc5)
        return M.nees(M.end_error(run, robot, lever), p, end_gt_cov(run.gt[-1], best.sd))

    def m_const(run):
        tt = run.t[-1] - run.t[0]
        p = tt * np.diag([cfit.sd["cd_pos"] ** 2, cfit.sd["cd_pos"] ** 2, cfit.sd["cd_head"] ** 2])
        return M.nees(M.end_error(run, robot, cfit.beta[3:5]), p, S_GT)

    models = {
        "today (2 constants)": m_today,
        f"mine {sel} (S_gt brief)": m_mine,
        f"mine {sel} + fitted GT": m_mine_gt,
        "constant diagonal": m_const,
    }
    res = score(held, models)
    table(res, list(models))
    # decomposition for the straight lines vs spot turns of ivanjko (by turn size)
    print("\n  ivanjko split by path (same columns):")
    sub = {
        "ivanjko lines": [x for x in held["ivanjko"] if abs(x[1].gt[-1, 2]) < 1],
        "ivanjko spot turns": [x for x in held["ivanjko"] if abs(x[1].gt[-1, 2]) >= 1],
    }
    res2 = score(sub, models)
    for m in res2:
        res2[m] = {g: v for g, v in res2[m].items() if "/" not in g and g != "all"}
    table(res2, list(models))
    print(f"\n(done in {time.time() - t0:.0f} s)")
    if args.synthetic:
        print(f"\n== 5. Synthetic check: {args.synthetic} sets from {sel} at the fitted values ==")
        synthetic(cal, robot, best, win, args.window, args.synthetic, args.seed)


if __name__ == "__main__":
    main()

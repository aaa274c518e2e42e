"""Issue 12, attempt b: the standstill-anchored likelihood, end to end (one command, < 2 min).

    .venv/bin/python docs/research/standstill/study.py [--synthetic 30]

Sections: 0 data and standstill points; 1 Monte Carlo check of the cross-covariance;
2 per protocol (P1, P2): geometry calibration, model selection (forward, LR at 5 %),
fitted parameters with 95 % profile intervals, held-out scores per kind for three models;
3 synthetic coverage (P1 calibration paths).
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")  # small matrices: BLAS threads only cost on a shared machine

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.stats import chi2

sys.path.insert(0, str(Path(__file__).resolve().parent))

import standstill as S  # noqa: E402

from odokit.calibration.noise import fit_noise, group_from_runs  # noqa: E402
from odokit.calibration.trajectory import calibrate_trajectory  # noqa: E402
from odokit.calibration.umbmark import endpoint_errors  # noqa: E402
from odokit.core.dead_reckoning import dead_reckon  # noqa: E402
from odokit.core.kinematics import integrate  # noqa: E402
from odokit.io.optiodom import bundled_set_dirs, read_set  # noqa: E402

S_GT = np.diag([1e-3, 1e-3, 2e-3]) ** 2
SCATTER = True  # GT noise informed by the GT scatter at rest (derivation 7); --no-scatter: v1
KINDS = ("square", "circular", "line", "turn")
CAND = {  # candidate terms: (variance names, fixed-effect indices)
    "T": (("turn",), ()),
    "E": (("along",), ()),
    "R": (("re_d", "re_b"), ()),
    "C": (("tau",), ()),
    "M": ((), (0,)),
    "L": ((), (1, 2)),
}
POST_HOC = {"D": (("turn_disp",), ())}  # --post-hoc-D: added after held-out scores were seen
DESC = {
    "D": "distance noise per radian turned [post hoc]",
    "T": "heading noise per radian turned",
    "E": "distance noise per metre",
    "R": "per-set random parameter offsets",
    "C": "start-clock offset variance",
    "M": "start-clock offset mean (fixed)",
    "L": "marker lever arm (fixed)",
}


def load() -> list[tuple[str, str, object]]:
    """(kind, set_id, run) of every bundled run, kinds' set IDs sorted."""
    out = []
    for kind in ("square", "circular", "ivanjko"):
        for d in sorted(bundled_set_dirs(kind), key=lambda p: p.name):
            s = read_set(d)
            out += [(kind, s.set_id, r) for r in s.runs]
    return out


def protocol(runs, name: str):
    ids = {
        k: sorted({s for kk, s, _ in runs if kk == k}) for k in ("square", "circular", "ivanjko")
    }
    if name == "P1":
        cal_sets = set(ids["square"])
    else:
        pick = lambda v, ks: {v[i] for i in ks}  # noqa: E731
        cal_sets = (
            pick(ids["square"], (0, 2))
            | pick(ids["circular"], (0, 2, 4, 6))
            | pick(ids["ivanjko"], (0, 2))
        )
    cal = [x for x in runs if x[1] in cal_sets]
    held = [x for x in runs if x[1] not in cal_sets]
    return cal, held, sorted(cal_sets)


def chibar_p(lr: float, df: int) -> float:
    """p-value for ``df`` variance components tested on the boundary (Self & Liang)."""
    lr = max(lr, 0.0)
    w = [math.comb(df, j) / 2**df for j in range(df + 1)]
    return float(sum(wj * (chi2.sf(lr, j) if j else float(lr <= 0)) for j, wj in enumerate(w)))


def model_of(terms: str, sym: bool = False) -> S.Model:
    free = ["k_sym"] if sym else ["k_left", "k_right"]
    fx: list[int] = []
    for t in terms:
        free += list(CAND[t][0])
        fx += list(CAND[t][1])
    return S.Model(tuple(free + ["gt_pos", "gt_head"]), tuple(sorted(fx)), use_scatter=SCATTER)


def select(ds: S.DataSet):
    fits: dict[str, S.Fit] = {}

    def get(terms: str) -> S.Fit:
        key = "".join(sorted(terms))
        if key not in fits:
            start: dict[str, float] = {}
            for f in fits.values():
                start.update(f.sd)
            fits[key] = S.fit(ds, model_of(key), start)
        return fits[key]

    rows = []
    sym = S.fit(ds, model_of("", sym=True))
    base = get("")
    lr = sym.deviance - base.deviance
    rows.append(("W+N vs k_L = k_R", "S+N", sym, -lr, chi2.sf(max(lr, 0), 1)))
    rows.append(("base: wheel noise (W) + GT noise (N)", "W+N", base, 0.0, float("nan")))
    current, remaining = "", list(CAND)
    while remaining:
        trial = []
        for t in remaining:
            f = get(current + t)
            cur = get(current)
            lr = cur.deviance - f.deviance
            nv, nf = len(CAND[t][0]), len(CAND[t][1])
            p = chibar_p(lr, nv) if nv else float(chi2.sf(max(lr, 0), nf))
            trial.append((p, t, lr, f))
            rows.append(
                (
                    f"W+N{'+' + '+'.join(current) if current else ''} + {t} ({DESC[t]})",
                    "".join(sorted(current + t)),
                    f,
                    lr,
                    p,
                )
            )
        p, t, lr, f = min(trial, key=lambda z: z[0])
        if p >= 0.05:
            break
        current += t
        remaining.remove(t)
    return "".join(sorted(current)), rows, fits, get


def today_model(cal, robot):
    """Today's two constants: end-point REML of k_L, k_R, groups = set x sense x kind."""
    groups: dict[tuple, list] = {}
    for kind, sid, r in cal:
        groups.setdefault((sid, r.sense, S.run_kind(kind, r)), []).append(r)
    gs = [
        group_from_runs(
            endpoint_errors(v, robot), [r.wheel_distances(robot) for r in v], robot.wheel_base
        )
        for v in groups.values()
    ]
    return fit_noise(gs, gt_sigma=(1e-3, 1e-3, 2e-3))


def nees(e: np.ndarray, p: np.ndarray) -> float:
    return float(e @ np.linalg.solve(p, e))


def score_table(rows: dict[str, dict[str, list[tuple[float, float, float]]]], title: str) -> None:
    """rows[model][kind] = list of (end NEES, joint NEES / dof, end position error m)."""
    print(f"\n  {title}")
    models = list(rows)
    print(f"  {'kind':<9}{'n':>3}" + "".join(f"{m:>34}" for m in models))
    print(f"  {'':<12}" + "".join(f"{'in95 +-se  meanNEES  joint/dof':>34}" for _ in models))
    for kind in (*KINDS, "all"):
        v0 = rows[models[0]].get(kind, [])
        if not v0:
            continue
        cells = []
        for m in models:
            v = np.array(rows[m][kind])
            p = float(np.mean(v[:, 0] <= S.CHI2_3_95))
            se = math.sqrt(p * (1 - p) / len(v))
            cells.append(
                f"{100 * p:4.0f}% +-{100 * se:3.0f} {v[:, 0].mean():9.2f} {v[:, 1].mean():9.2f}"
            )
        rms = 1e3 * math.sqrt(np.mean(np.array(rows[models[0]][kind])[:, 2] ** 2))
        print(
            f"  {kind:<9}{len(v0):>3}"
            + "".join(f"{c:>34}" for c in cells)
            + f"   RMS pos {rms:5.1f} mm"
        )


def run_protocol(name: str, runs, synthetic: int, seed: int, profiles: bool = True) -> None:
    t0 = time.time()
    cal, held, cal_sets = protocol(runs, name)
    print(
        f"\n================ {name}: calibration sets {', '.join(cal_sets)} ({len(cal)} runs); held out {len(held)} runs"
    )
    nominal = read_set(sorted(bundled_set_dirs("square"), key=lambda p: p.name)[0]).robot()
    tc = calibrate_trajectory([r for _, _, r in cal], nominal)
    robot = tc.robot
    p = np.array([robot.left_diameter, robot.right_diameter, robot.wheel_base])
    sig_cal = tc.cov / np.outer(p, p)
    print(
        f"  geometry (calibrate_trajectory, window 40): D_L {robot.left_diameter:.6f} D_R {robot.right_diameter:.6f} B {robot.wheel_base:.6f} m; "
        f"rel. sd {np.array2string(1e3 * np.sqrt(np.diag(sig_cal)), precision=3)} x1e-3 (reduced chi2 {tc.chi2 / tc.dof:.2f})"
    )
    blocks = [S.build_run(r, robot, sid, kind) for kind, sid, r in cal]
    ds = S.assemble(blocks, sig_cal)
    print(
        f"  standstill points per calibration run: {sorted({b.idx.size for b in blocks})} -> {ds.n} observations; "
        f"GT scatter at rest: sd x,y {1e3 * math.sqrt(ds.ss_xy / ds.dof_xy):.3f} mm, heading {1e3 * math.sqrt(ds.ss_th / ds.dof_th):.3f} mrad ({ds.dof_th} dof)"
    )
    sel, rows, fits, get = select(ds)
    print(f"  {'model':<78}{'-2logL':>10}{'k':>3}{'AIC':>10}{'BIC':>10}{'LR':>8}{'p':>8}")
    for desc, _, f, lr, pv in rows:
        print(
            f"  {desc:<78}{f.deviance:10.2f}{f.model.n_params:3d}{f.aic:10.2f}{f.bic:10.2f}{lr:8.2f}{pv:8.3f}"
        )
    best = get(sel)
    full = get("".join(sorted(CAND)))
    print(
        f"  selected: W+N{'+' + '+'.join(sel) if sel else ''} (-2logL {best.deviance:.2f}); all terms: -2logL {full.deviance:.2f}, AIC {full.aic:.2f}, BIC {full.bic:.2f}"
    )
    if profiles:
        print("  fitted parameters (ML), 95 % profile-likelihood intervals:")
        for k in best.model.free:
            lo, hi = S.profile_interval(ds, best, k)
            print(f"    {k:<10}{best.sd[k]:10.3e}  [{lo:.3e}, {hi:.3e}] {S.UNIT_LABEL[k]}")
        for i, j in enumerate(best.model.fixed_effects):
            k = S.FIXED_NAMES[j]
            lo, hi = S.profile_interval(ds, best, k)
            print(
                f"    {k:<10}{best.beta[i]:+10.3e}  [{lo:+.3e}, {hi:+.3e}] (Wald se {math.sqrt(best.beta_cov[i, i]):.2e})"
            )
    cd = S.fit(ds, S.Model(("cd_pos", "cd_head", "gt_pos", "gt_head"), (), (), (), False, SCATTER))
    print(
        f"  constant diagonal: q_pos {cd.sd['cd_pos'] ** 2:.3e} m^2/m, q_head {cd.sd['cd_head'] ** 2:.3e} rad^2/rad, "
        f"GT {cd.sd['gt_pos']:.2e} m {cd.sd['gt_head']:.2e} rad; -2logL {cd.deviance:.2f} (k=4, AIC {cd.aic:.2f})"
    )
    today = today_model(cal, robot)
    print(
        f"  today's end-point REML: k_L {today.k_left:.3e} {today.k_left_ci}, k_R {today.k_right:.3e} {today.k_right_ci}"
    )
    # in-sample check of the selected model on its own calibration end points (diagnostic)
    ins = {}
    for b in blocks:
        one = S.assemble([b], sig_cal)
        mu, v = S.predict(one, best)
        ins.setdefault(b.kind, []).append(nees(one.y[-3:] - mu[-3:], v[-3:, -3:]))
    print(
        "  in-sample (calibration runs' own end points, selected model + fitted GT): "
        + "; ".join(
            f"{k} n={len(v)} in95 {100 * np.mean(np.array(v) <= S.CHI2_3_95):.0f}% mean NEES {np.mean(v):.2f}"
            for k, v in ins.items()
        )
    )
    # ---------------- held out
    res: dict[str, dict[str, dict[str, list]]] = {v: {} for v in ("fitted GT", "fixed S_gt")}
    for kind, sid, r in held:
        b = S.build_run(r, robot, sid, kind)
        one = S.assemble([b], sig_cal)
        dl, dr = r.wheel_distances(robot)
        pos_err = float(np.hypot(*b.y[-3:-1]))
        k3 = slice(one.n - 3, one.n)
        out = {}
        for mname, f in (("selected", best), ("all terms", full), ("const diag", cd)):
            mu, v = S.predict(one, f)
            g = S.gt_part(one, f)
            e = one.y - mu
            v_fix_gt = v - g + np.kron(np.eye(one.n // 3), S_GT)
            out[mname] = {
                "fitted GT": (nees(e[k3], v[k3, k3]), nees(e, v) / one.n, pos_err),
                "fixed S_gt": (nees(e[k3], v_fix_gt[k3, k3]), nees(e, v_fix_gt) / one.n, pos_err),
            }
        rt = dead_reckon(dl, dr, robot.wheel_base, today.k_left, today.k_right, engine="numpy")
        e_t = r.gt[-1] - rt.pose
        e_t[2] = S.wrap(e_t[2])
        vt = nees(e_t, rt.cov + S_GT)
        out["today"] = {"fitted GT": (vt, vt / 3, pos_err), "fixed S_gt": (vt, vt / 3, pos_err)}
        for variant in res:
            for mname in ("today", "selected", "all terms", "const diag"):
                for g in (b.kind, "all"):
                    res[variant].setdefault(mname, {}).setdefault(g, []).append(out[mname][variant])
    for variant in res:
        score_table(
            res[variant],
            f"held-out, {name}, + {variant} (today's always + fixed S_gt; joint = end here, K = 1)",
        )
    print(f"  ({name} done in {time.time() - t0:.0f} s)")
    if synthetic:
        synthetic_check(cal, blocks, ds, robot, sig_cal, best, synthetic, seed)


def simulate(cal, blocks, ds: S.DataSet, robot, sig_cal, f: S.Fit, rng) -> np.ndarray:
    """One synthetic data set of stacked standstill errors from the fitted model:
    per-sample input errors integrated exactly, calibration and per-set parameter errors,
    start-clock offsets, lever arm and GT noise (linear terms, derivations 2-4)."""
    sd = f.sd
    fx = dict(zip([S.FIXED_NAMES[j] for j in f.model.fixed_effects], f.beta, strict=True))
    d_cal = rng.multivariate_normal(np.zeros(3), sig_cal)
    sets = sorted({b.set_id for b in blocks})
    s_re = np.array([sd.get("re_d", 0.0), sd.get("re_d", 0.0), sd.get("re_b", 0.0)])
    d_set = {s: rng.standard_normal(3) * s_re for s in sets}
    kl = sd.get("k_left", sd.get("k_sym", 0.0))
    kr = sd.get("k_right", sd.get("k_sym", 0.0))
    ys = []
    for (kind, sid, r), b in zip(cal, blocks, strict=True):
        dl, dr = r.wheel_distances(robot)
        dlt = dl * (1 + d_cal[0] + d_set[sid][0]) + kl * np.sqrt(np.abs(dl)) * rng.standard_normal(
            dl.size
        )
        drt = dr * (1 + d_cal[1] + d_set[sid][1]) + kr * np.sqrt(np.abs(dr)) * rng.standard_normal(
            dr.size
        )
        bt = robot.wheel_base * (1 + d_cal[2] + d_set[sid][2])
        ds_, dth = 0.5 * (dlt + drt), (drt - dlt) / bt
        dth = dth + sd.get("turn", 0.0) * np.sqrt(np.abs(dth)) * rng.standard_normal(dth.size)
        ds_ = ds_ + sd.get("along", 0.0) * np.sqrt(np.abs(ds_)) * rng.standard_normal(ds_.size)
        ds_ = ds_ + sd.get("turn_disp", 0.0) * np.sqrt(np.abs(dth)) * rng.standard_normal(ds_.size)
        true = integrate(ds_ - 0.5 * dth, ds_ + 0.5 * dth, 1.0)[b.idx]
        e = (true - b.odo).ravel()
        tau0 = fx.get("mu_tau", 0.0) + sd.get("tau", 0.0) * rng.standard_normal()
        e += (
            b.x[:, 0] * tau0
            + b.x[:, 1] * fx.get("lever_x", 0.0)
            + b.x[:, 2] * fx.get("lever_y", 0.0)
        )
        n_gt = np.array([sd.get("gt_pos", 0.0)] * 2 + [sd.get("gt_head", 0.0)])
        k = b.idx.size
        ph0 = np.concatenate([S.phi(b.odo[i], np.zeros(3)) for i in range(k)])
        e += (rng.standard_normal((k, 3)) * n_gt).ravel() - ph0 @ (rng.standard_normal(3) * n_gt)
        ys.append(e)
    sxy, sth = sd.get("gt_pos", 0.0), sd.get("gt_head", 0.0)
    ss = (sxy**2 * rng.chisquare(ds.dof_xy), sth**2 * rng.chisquare(ds.dof_th))
    return np.concatenate(ys), ss


def synthetic_check(cal, blocks, ds, robot, sig_cal, best: S.Fit, n_sets: int, seed: int) -> None:
    print(
        f"\n== Synthetic check: {n_sets} data sets from the selected model on the calibration paths, refit, profile intervals =="
    )
    rng = np.random.default_rng(seed)
    names = list(best.model.free) + [S.FIXED_NAMES[j] for j in best.model.fixed_effects]
    truth = {
        **best.sd,
        **dict(zip([S.FIXED_NAMES[j] for j in best.model.fixed_effects], best.beta, strict=True)),
    }
    hits = {k: 0 for k in names}
    est = {k: [] for k in names}
    t0 = time.time()
    for _ in range(n_sets):
        y, (sxy, sth) = simulate(cal, blocks, ds, robot, sig_cal, best, rng)
        dsy = S.DataSet(
            ds.blocks,
            y,
            ds.x,
            ds.units,
            ds.v_fix,
            ds.slices,
            ds.jsys,
            sxy,
            ds.dof_xy,
            sth,
            ds.dof_th,
        )
        f = S.fit(dsy, best.model, best.sd)
        vals = {
            **f.sd,
            **dict(zip([S.FIXED_NAMES[j] for j in f.model.fixed_effects], f.beta, strict=True)),
        }
        for k in names:
            lo, hi = S.profile_interval(dsy, f, k)
            hits[k] += lo <= truth[k] <= hi
            est[k].append(vals[k])
    print(
        f"  {'parameter':<10}{'truth':>11}{'mean est':>11}{'sd est':>10}{'bias/se':>9}{'coverage':>16}"
    )
    for k in names:
        v = np.array(est[k])
        p = hits[k] / n_sets
        print(
            f"  {k:<10}{truth[k]:11.3e}{v.mean():11.3e}{v.std(ddof=1):10.2e}{(v.mean() - truth[k]) / (v.std(ddof=1) / math.sqrt(n_sets)):9.2f}"
            f"{100 * p:9.0f}% +-{100 * math.sqrt(p * (1 - p) / n_sets):3.0f}"
        )
    print(f"  ({time.time() - t0:.0f} s)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--synthetic", type=int, default=0)
    ap.add_argument("--synthetic-protocol", default="P2")
    ap.add_argument("--post-hoc-D", action="store_true")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--protocols", default="P1,P2")
    ap.add_argument(
        "--no-scatter", action="store_true", help="v1: GT noise from the standstill errors alone"
    )
    args = ap.parse_args()
    global SCATTER
    SCATTER = not args.no_scatter
    t0 = time.time()
    runs = load()
    print(
        "== 0. Standstill points (both wheels' ticks 0 for >= 5 samples, GT net motion < 10 mm/s, 0.05 rad/s)"
    )
    counts: dict[str, list[int]] = {}
    moving = 0
    for kind, _, r in runs:
        counts.setdefault(kind, []).append(S.standstill_points(r).size)
        moving += bool(
            np.linalg.norm(S.start_velocity(r)[:2]) > 0.005 or abs(S.start_velocity(r)[2]) > 0.05
        )
    for k, v in counts.items():
        print(
            f"  {k:<9} runs {len(v):2d}: standstill points per run {dict(zip(*np.unique(v, return_counts=True)))}"
        )
    print(
        f"  runs whose GT moves over its first 0.1 s (start not a standstill): {moving}/{len(runs)}"
    )
    print(
        "\n== 1. Monte Carlo check of Cov(e(s), e(t)) = P(s) Phi(t, s)^T (4 standstills, 20000 reps, wheel noise + turn slip)"
    )
    for seed in (0, 1):
        print("  ", {k: round(v, 4) for k, v in S.monte_carlo_cross_check(seed=seed).items()})
    if args.post_hoc_D:
        CAND.update(POST_HOC)
        print(
            "\n** POST HOC: candidate D (distance noise per radian turned) added after held-out scores were seen **"
        )
    for name in args.protocols.split(","):
        run_protocol(
            name, runs, args.synthetic if name == args.synthetic_protocol else 0, args.seed
        )
    print(f"\n(total {time.time() - t0:.0f} s)")


if __name__ == "__main__":
    main()

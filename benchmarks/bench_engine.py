"""Benchmark: the covariance-history engines against a fused compiled limit, 10^4 to 10^7.

For each log length N (a gentle 20 Hz log, :func:`_timing.gentle_log`) it times
``dead_reckon(..., engine="numpy")``, ``engine="numba"`` and the *limit*: one fused
compiled pass of the same maths written here without any of odokit's wrapping (no input
checks, no engine choice, the series length fixed in advance), into freshly allocated
outputs. Baseline and candidates are interleaved in the same run (medians of
``--repeat``); on a shared machine the ratios, not the seconds, are what to compare.
Time per sample across N shows how each engine grows (linear: constant ns/sample).

Peak memory is measured in a child process per engine with ``tracemalloc`` (numpy reports
its buffers to it), beyond the inputs, as a multiple of the outputs' size.

    python benchmarks/bench_engine.py [--sizes 1e4,1e5,1e6,1e7] [--repeat 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
from _timing import gentle_log
from numba import njit

from odokit import dead_reckon
from odokit.core._moments import MOMENT_NAMES, SERIES, n_terms
from odokit.core._special import SINC_COEFFICIENTS

B, KL, KR = 0.3, 1e-3, 2e-3
_TABLE = np.ascontiguousarray(np.array([SERIES[n][1] for n in MOMENT_NAMES]).T)
_ODD = np.array([SERIES[n][0] for n in MOMENT_NAMES], dtype=np.int64)


@njit(cache=False)
def _fused(dl, dr, b, kl, kr, nt, table, odd, sinc_c, poses, covs):  # type: ignore[no-untyped-def]
    """Poses and covariances in one pass: arc, 14 moments (series), eq. 25, Kelly eq. 9."""
    m = np.empty(table.shape[1])
    xx = xy = xt = yy = yt = tt = 0.0
    px = py = pt = 0.0
    poses[0, :] = 0.0
    covs[0, :, :] = 0.0
    for i in range(dl.shape[0]):
        ds = 0.5 * (dl[i] + dr[i])
        a = (dr[i] - dl[i]) / b
        h2 = 0.25 * a * a
        sh = sinc_c[sinc_c.shape[0] - 1]
        for t in range(sinc_c.shape[0] - 2, -1, -1):
            sh = sh * h2 + sinc_c[t]
        dx = ds * sh * np.cos(pt + 0.5 * a)
        dy = ds * sh * np.sin(pt + 0.5 * a)
        c, s = np.cos(pt), np.sin(pt)
        px += dx
        py += dy
        pt += a
        poses[i + 1, 0], poses[i + 1, 1], poses[i + 1, 2] = px, py, pt
        a2 = a * a
        for j in range(m.shape[0]):
            v = table[nt - 1, j]
            for t in range(nt - 2, -1, -1):
                v = v * a2 + table[t, j]
            m[j] = v * a if odd[j] else v
        ql, qr = kl * kl * abs(dl[i]), kr * kr * abs(dr[i])
        q_ss, q_st, q_tt = 0.25 * (ql + qr), (qr - ql) / (2.0 * b), (ql + qr) / (b * b)
        qd, qdd = q_st * ds, q_tt * ds * ds
        bxx = q_ss * m[0] - 2.0 * qd * m[8] + qdd * m[12]
        bxy = q_ss * m[2] + qd * (m[7] - m[10]) - qdd * m[13]
        bxt = q_st * m[3] - q_tt * ds * m[6]
        byy = q_ss * m[1] + 2.0 * qd * m[9] + qdd * m[11]
        byt = q_st * m[4] + q_tt * ds * m[5]
        xt2, yt2 = xt - dy * tt, yt + dx * tt
        xx += -dy * (xt + xt2) + c * c * bxx - 2.0 * c * s * bxy + s * s * byy
        xy += -dy * yt + dx * xt2 + c * s * (bxx - byy) + (c * c - s * s) * bxy
        yy += dx * (yt + yt2) + s * s * bxx + 2.0 * c * s * bxy + c * c * byy
        xt = xt2 + c * bxt - s * byt
        yt = yt2 + s * bxt + c * byt
        tt += q_tt
        k = i + 1
        covs[k, 0, 0], covs[k, 0, 1], covs[k, 0, 2] = xx, xy, xt
        covs[k, 1, 0], covs[k, 1, 1], covs[k, 1, 2] = xy, yy, yt
        covs[k, 2, 0], covs[k, 2, 1], covs[k, 2, 2] = xt, yt, tt


def limit(dl: np.ndarray, dr: np.ndarray, nt: int) -> tuple[np.ndarray, np.ndarray]:
    n = dl.shape[0]
    poses, covs = np.empty((n + 1, 3)), np.empty((n + 1, 3, 3))
    _fused(dl, dr, B, KL, KR, nt, _TABLE, _ODD, SINC_COEFFICIENTS, poses, covs)
    return poses, covs


def _peak(engine: str, n: int) -> float:
    """Peak traced memory beyond the inputs of one run, in multiples of the outputs."""
    code = (
        "import sys, tracemalloc; sys.path.insert(0, 'benchmarks')\n"
        "from _timing import gentle_log; from odokit import dead_reckon\n"
        f"dl, dr = gentle_log({n})\n"
        f"dead_reckon(dl[:10], dr[:10], {B}, {KL}, {KR}, engine='{engine}')\n"
        f"tracemalloc.start(); r = dead_reckon(dl, dr, {B}, {KL}, {KR}, engine='{engine}')\n"
        "print(tracemalloc.get_traced_memory()[1] / (r.poses.nbytes + r.covs.nbytes))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout)


def run_size(n: int, repeat: int) -> dict[str, float]:
    dl, dr = gentle_log(n)
    nt = n_terms(float(np.max(np.abs((dr - dl) / B))))
    runs: dict[str, Callable[[], object]] = {
        "numpy": lambda: dead_reckon(dl, dr, B, KL, KR, engine="numpy"),
        "numba": lambda: dead_reckon(dl, dr, B, KL, KR, engine="numba"),
        "limit": lambda: limit(dl, dr, nt),
    }
    times: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeat):  # interleaved: each round runs all three
        for k, fn in runs.items():
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    med = {k: statistics.median(v) for k, v in times.items()}
    return {
        "n": n,
        **{f"{k}_s": v for k, v in med.items()},
        **{f"{k}_ns_per_sample": v / n * 1e9 for k, v in med.items()},
        "numba_over_limit": med["numba"] / med["limit"],
        "numpy_over_limit": med["numpy"] / med["limit"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1e4,1e5,1e6,1e7")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-memory", action="store_true")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    sizes = [int(float(s)) for s in a.sizes.split(",")]
    dl, dr = gentle_log(16)
    dead_reckon(dl, dr, B, KL, KR, engine="numba")  # numba's load/compile, not timed
    limit(dl, dr, 2)
    # the call's fixed cost: 10 samples, median of many
    fixed = []
    for _ in range(200):
        t = time.perf_counter()
        dead_reckon(dl[:10], dr[:10], B, KL, KR, engine="numba")
        fixed.append(time.perf_counter() - t)
    rows = []
    for n in sizes:
        row = run_size(n, a.repeat if n < 10**7 else max(3, a.repeat // 2))
        if not a.no_memory and n >= 10**6:
            row["numpy_peak_over_outputs"] = _peak("numpy", n)
            row["numba_peak_over_outputs"] = _peak("numba", n)
        rows.append(row)
    res = {"numba_call_10_samples_us": statistics.median(fixed) * 1e6, "sizes": rows}
    if a.json:
        print(json.dumps(res))
        return
    print(f"dead_reckon(engine='numba') on 10 samples: {res['numba_call_10_samples_us']:.0f} us")
    print("      N   numpy s  numba s  limit s | ns/sample numpy numba limit | numba/limit  peak")
    for r in rows:
        peak = (
            f"numpy {r['numpy_peak_over_outputs']:.2f}x numba {r['numba_peak_over_outputs']:.2f}x"
            if "numpy_peak_over_outputs" in r
            else ""
        )
        print(
            f"{r['n']:>8.0e} {r['numpy_s']:8.3f} {r['numba_s']:8.3f} {r['limit_s']:8.3f} |"
            f" {r['numpy_ns_per_sample']:9.0f} {r['numba_ns_per_sample']:5.0f}"
            f" {r['limit_ns_per_sample']:5.0f} | {r['numba_over_limit']:10.2f}  {peak}"
        )
    print(
        "targets: numba/limit <= 1.3; numpy 1e7 <= 3.5 s, peak <= 1.2x outputs"
        f" (medians of {a.repeat}, interleaved)"
    )


if __name__ == "__main__":
    main()

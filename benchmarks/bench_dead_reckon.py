"""Benchmark: dead_reckon with covariance history vs the per-sample recursion in Python.

The baseline is what one writes without odokit: for every sample, the Jacobians of the
arc and ``P <- F P F^T + G Q G^T`` with numpy 3 x 3 arithmetic in a Python loop. It is timed
on ``--baseline-samples`` samples and scaled linearly to the full log (its cost per sample
is constant); both are measured in the same run, and the ratio is what counts on a noisy
machine. Medians over ``--repeat`` runs.

    python benchmarks/bench_dead_reckon.py [--samples 1000000] [--repeat 7]
"""

from __future__ import annotations

import argparse
import json
from functools import partial

import numpy as np
from _timing import gentle_log, median_time

from odokit import dead_reckon


def baseline_loop(dl: np.ndarray, dr: np.ndarray, b: float, kl: float, kr: float) -> np.ndarray:
    """The per-sample recursion as one writes it with numpy: lean, no validation."""
    x = y = th = 0.0
    p = np.zeros((3, 3))
    f = np.eye(3)
    g = np.zeros((3, 2))
    for i in range(dl.size):
        ds = 0.5 * (dl[i] + dr[i])
        dth = (dr[i] - dl[i]) / b
        phi = th + 0.5 * dth
        c, s = np.cos(phi), np.sin(phi)
        f[0, 2] = -ds * s
        f[1, 2] = ds * c
        g[0, 0] = g[0, 1] = 0.5 * c
        g[1, 0] = g[1, 1] = 0.5 * s
        g[0, 0] += 0.5 * ds * s / b
        g[0, 1] -= 0.5 * ds * s / b
        g[1, 0] -= 0.5 * ds * c / b
        g[1, 1] += 0.5 * ds * c / b
        g[2, 0], g[2, 1] = -1.0 / b, 1.0 / b
        q = np.diag([kl * kl * abs(dl[i]), kr * kr * abs(dr[i])])
        p = f @ p @ f.T + g @ q @ g.T
        x += ds * c
        y += ds * s
        th += dth
    return p


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--baseline-samples", type=int, default=20_000)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    n = a.samples
    b = 0.3
    dl, dr = gentle_log(n, b)
    times = {}
    for engine in ("numpy", "numba"):
        dead_reckon(dl[:1000], dr[:1000], b, 0.01, 0.012, engine=engine)  # warm-up
        times[engine] = median_time(
            partial(dead_reckon, dl, dr, b, 0.01, 0.012, engine=engine), a.repeat
        )
    t_ours = times["numba"]
    m = a.baseline_samples
    t_base_part = median_time(lambda: baseline_loop(dl[:m], dr[:m], b, 0.01, 0.012), 3)
    t_base = t_base_part * n / m
    res = {
        "samples": n,
        "dead_reckon_numpy_s": times["numpy"],
        "dead_reckon_s": t_ours,
        "baseline_per_sample_us": 1e6 * t_base_part / m,
        "baseline_s_scaled": t_base,
        "speedup": t_base / t_ours,
    }
    if a.json:
        print(json.dumps(res))
        return
    print(f"dead_reckon, covariance at every sample, N = {n:,} (medians of {a.repeat}):")
    print(f"  engine='numba' (odokit[fast]): {t_ours * 1e3:.0f} ms")
    print(f"  engine='numpy' (no compiled code): {times['numpy'] * 1e3:.0f} ms")
    print(
        f"per-sample recursion in a Python loop: {res['baseline_per_sample_us']:.1f} us/sample"
        f" -> {t_base:.1f} s for N"
    )
    print(f"speed-up: numba {res['speedup']:.0f}x, numpy {t_base / times['numpy']:.0f}x")


if __name__ == "__main__":
    main()

"""Benchmark: Kelly's engine, P at every sample of a 10^6-sample trajectory, against the
step-by-step recursion ``P <- Phi P Phi^T + U_i`` in a Python loop (same per-sample U_i),
timed in the same run (the loop on a prefix, scaled; its cost per sample is constant).

    python benchmarks/bench_kelly.py [--samples 1000000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial

import numpy as np
from _timing import gentle_log, median_time

from odokit.core.kelly import EncoderNoise, GyroNoise, Trajectory, WheelNoise, propagate


def loop(traj: Trajectory, inc: np.ndarray, m: int) -> np.ndarray:
    p = np.zeros((3, 3))
    t = np.eye(3)
    u = np.zeros((3, 3))
    for i in range(m):
        t[0, 2] = -(traj.poses[i + 1, 1] - traj.poses[i, 1])
        t[1, 2] = traj.poses[i + 1, 0] - traj.poses[i, 0]
        c = inc[:, i]
        u[0, 0], u[0, 1], u[0, 2], u[1, 1], u[1, 2], u[2, 2] = c
        u[1, 0], u[2, 0], u[2, 1] = c[1], c[2], c[4]
        p = t @ p @ t.T + u
    return p


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--loop-samples", type=int, default=50_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    n = a.samples
    b = 0.3
    traj = Trajectory.from_wheels(*gentle_log(n, b), b, speed=0.5)
    model = WheelNoise(0.01, 0.012) + EncoderNoise(1e-4) + GyroNoise(1e-6)
    med = {}
    for engine in ("numba", "numpy"):
        propagate(traj, model, engine=engine)  # warm-up (compile or load)
        med[engine] = median_time(partial(propagate, traj, model, engine=engine), a.repeat)
    ours = med["numba"]
    inc = np.sum([s.increments(traj) for s in model.sources], axis=0)
    t = time.perf_counter()
    loop(traj, inc, a.loop_samples)
    per = (time.perf_counter() - t) / a.loop_samples
    res = {
        "samples": n,
        "engine_s": ours,
        "numpy_engine_s": med["numpy"],
        "loop_us_per_sample": per * 1e6,
        "loop_s_scaled": per * n,
        "speedup": per * n / ours,
    }
    if a.json:
        print(json.dumps(res))
        return
    print(
        f"Kelly engine, 3 sources, P at every sample, N = {n:,} (medians of {a.repeat}): "
        f"numba {ours * 1e3:.0f} ms, numpy {med['numpy'] * 1e3:.0f} ms"
    )
    print(
        f"step-by-step recursion in a Python loop: {per * 1e6:.1f} us/sample -> "
        f"{per * n:.1f} s for N"
    )
    print(f"speed-up: numba {res['speedup']:.0f}x, numpy {per * n / med['numpy']:.0f}x")


if __name__ == "__main__":
    main()

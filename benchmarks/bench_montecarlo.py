"""Benchmark: the paper's Monte Carlo (10^4 runs x 10^4 partitions of one arc) against a floor.

The floor is what numpy needs on one core just to draw the 2 x 10^8 normal variates and
take 10^8 sines and 10^8 cosines (in blocks of 10^6 with reused buffers, its best case),
measured in the same run. The target: the simulation with 2 workers takes at most that.

    python benchmarks/bench_montecarlo.py [--runs 10000] [--partitions 10000] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from odokit.core.montecarlo import simulate


def floor_seconds(n_partitions_total: int, block: int = 1_000_000) -> float:
    rng = np.random.default_rng(0)
    z = np.empty(2 * block)
    x = rng.random(block)
    out = np.empty(block)
    t = time.perf_counter()
    for _ in range(n_partitions_total // block):
        rng.standard_normal(out=z)
        np.sin(x, out=out)
        np.cos(x, out=out)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--partitions", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--engine", default="auto")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    args = ([3.0], [1.0], 0.4, 0.003, 0.002)
    simulate(*args, runs=8, partitions=8, seed=0, workers=1, engine=a.engine)  # compile/load
    sims, floors = [], []
    for _ in range(a.repeat):
        t = time.perf_counter()
        r = simulate(
            *args, runs=a.runs, partitions=a.partitions, seed=1, workers=a.workers, engine=a.engine
        )
        sims.append(time.perf_counter() - t)
        floors.append(floor_seconds(a.runs * a.partitions))
    res = {
        "runs": a.runs,
        "partitions": a.partitions,
        "workers": a.workers,
        "engine": r.engine,
        "simulate_s": float(np.median(sims)),
        "floor_s": float(np.median(floors)),
    }
    res["ratio"] = res["simulate_s"] / res["floor_s"]
    if a.json:
        print(json.dumps(res))
        return
    print(
        f"simulate {a.runs} runs x {a.partitions} partitions, {a.workers} workers, "
        f"engine {r.engine}: {res['simulate_s']:.2f} s (median of {a.repeat})"
    )
    print(f"floor (numpy, 1 core: 2 normals + 1 sin + 1 cos per partition): {res['floor_s']:.2f} s")
    print(f"ratio simulate / floor: {res['ratio']:.2f} (target <= 1)")


if __name__ == "__main__":
    main()

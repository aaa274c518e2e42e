"""Benchmark: the paper's Monte Carlo (10^4 runs x 10^4 partitions of one arc) against limits.

Two references, each measured in the same run, interleaved with the simulation (medians of
``--repeat``, CPU time of this process so that other jobs on shared cores count less; the
pool's wall time; on a shared machine the ratios are what to compare):

* the *compiled limit*: one fused compiled loop per run written here, drawing from the same
  PCG64 streams (``SeedSequence(seed, spawn_key=(r,))``) and integrating the same arcs, with
  nothing around it (no tasks, no chunks, no pool). Its end poses are checked to be bit for
  bit those of ``simulate``. Target: ``simulate(workers=1) / limit <= 1.05``.
* the *numpy floor*: what numpy needs on one core just to draw the 2 x 10^8 normals and take
  10^8 sines and cosines (blocks of 10^6 with reused buffers, its best case).

With ``--workers 2`` the pool's time is also shown against the limit divided by 2.

    python benchmarks/bench_montecarlo.py [--runs 10000] [--partitions 10000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from typing import TypeVar

import numpy as np
from numba import njit

from odokit.core._special import SINC_COEFFICIENTS
from odokit.core.montecarlo import simulate

ARGS = ([3.0], [1.0], 0.4, 0.003, 0.002)
T = TypeVar("T")


@njit(cache=False)
def _limit_run(g, x, y, th, dl, dr, sl, sr, n, b, sinc_c):  # type: ignore[no-untyped-def]
    for _ in range(n):
        left = dl + sl * g.standard_normal()
        right = dr + sr * g.standard_normal()
        a = (right - left) / b
        h = 0.5 * a
        if abs(h) < 1.0:
            h2 = h * h
            sh = sinc_c[-1]
            for t in range(sinc_c.shape[0] - 2, -1, -1):
                sh = sh * h2 + sinc_c[t]
        else:
            sh = np.sin(h) / h
        chord = 0.5 * (left + right) * sh
        x += chord * np.cos(th + h)
        y += chord * np.sin(th + h)
        th += a
    return x, y, th


def limit(runs: int, partitions: int, seed: int) -> np.ndarray:
    """End poses of the simulation of ARGS (pose0 = 0, cov0 = 0) by the fused loop."""
    (left,), (right,), b, kl, kr = ARGS
    dl, dr = left / partitions, right / partitions
    sl, sr = kl * np.sqrt(abs(dl)), kr * np.sqrt(abs(dr))
    out = np.empty((runs, 3))
    for r in range(runs):
        g = np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(r,))))
        g.standard_normal(3)  # the initial pose's draws (cov0 = 0: they move nothing)
        args = (dl, dr, sl, sr, partitions, b, SINC_COEFFICIENTS)
        out[r] = _limit_run(g, 0.0, 0.0, 0.0, *args)
    return out


def floor_seconds(n_partitions_total: int, block: int = 1_000_000) -> float:
    rng = np.random.default_rng(0)
    z = np.empty(2 * block)
    x = rng.random(block)
    out = np.empty(block)
    t = time.process_time()
    for _ in range(max(1, n_partitions_total // block)):
        rng.standard_normal(out=z)
        np.sin(x, out=out)
        np.cos(x, out=out)
    return time.process_time() - t


def _timed(fn: Callable[[], T], clock: Callable[[], float] = time.process_time) -> tuple[float, T]:
    t = clock()
    out = fn()
    return clock() - t, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--partitions", type=int, default=10_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    m, n = a.runs, a.partitions
    simulate(*ARGS, runs=8, partitions=8, seed=0, workers=1, engine="numba")  # compile/load
    limit(2, 8, 0)
    t: dict[str, list[float]] = {"one": [], "pool": [], "limit": [], "floor": []}
    for _ in range(a.repeat):  # interleaved
        s, r1 = _timed(lambda: simulate(*ARGS, runs=m, partitions=n, seed=1, workers=1))
        t["one"].append(s)
        s, ref = _timed(lambda: limit(m, n, 1))
        t["limit"].append(s)
        if not np.array_equal(ref, r1.samples):
            raise SystemExit("the limit is not bit-identical to simulate: fix the benchmark")
        if a.workers > 1:
            pool = lambda: simulate(*ARGS, runs=m, partitions=n, seed=1, workers=a.workers)  # noqa: E731
            s, rp = _timed(pool, time.perf_counter)  # wall time: the work is in the children
            t["pool"].append(s)
            assert np.array_equal(rp.samples, r1.samples)
        t["floor"].append(floor_seconds(m * n))
    med = {k: statistics.median(v) for k, v in t.items() if v}
    res = {"runs": m, "partitions": n, "workers": a.workers, "engine": r1.engine}
    res |= {f"{k}_s": v for k, v in med.items()}
    res["one_over_limit"] = med["one"] / med["limit"]
    res["limit_over_numpy_floor"] = med["limit"] / med["floor"]
    if "pool" in med:
        res["pool_over_limit_per_worker"] = med["pool"] / (med["limit"] / a.workers)
    if a.json:
        print(json.dumps(res))
        return
    print(f"simulate {m} runs x {n} partitions, engine {r1.engine} (medians of {a.repeat}):")
    print(f"  1 worker {med['one']:.2f} s; compiled limit (same streams) {med['limit']:.2f} s")
    print(f"  ratio simulate / limit: {res['one_over_limit']:.3f} (target <= 1.05)")
    if "pool" in med:
        print(
            f"  {a.workers} workers {med['pool']:.2f} s: {res['pool_over_limit_per_worker']:.2f}"
            f" x limit / {a.workers} (shared cores: other load inflates this)"
        )
    print(f"  numpy floor (2 normals + sin + cos per partition, 1 core): {med['floor']:.2f} s")


if __name__ == "__main__":
    main()

"""Benchmark: ``classical_predict`` (vectorized) against the move-by-move loop it replaced.

The baseline is the 0.2 implementation: :func:`odokit.classical_step` called once per move
in a Python loop (eqs. 1-3 with 3 x 3 numpy matrices). It is timed on ``--baseline``
moves and scaled linearly (its cost per move is constant); the vectorized version runs the
full ``--samples``. Both in the same run, interleaved, medians of ``--repeat``.
Target: 10^6 moves in at most 1 s.

    python benchmarks/bench_classical.py [--samples 1000000] [--baseline 5000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
from _timing import gentle_log

from odokit import classical_predict, classical_step

B, KL, KR = 0.3, 3e-3, 2e-3


def loop(dl: np.ndarray, dr: np.ndarray) -> np.ndarray:
    pose, cov = np.zeros(3), np.zeros((3, 3))
    for left, right in zip(dl, dr, strict=True):
        q = KL * KL * abs(left) + KR * KR * abs(right)
        d, a = 0.5 * (left + right), (right - left) / B
        pose, cov = classical_step(pose, cov, d, a, 0.25 * q, q / (B * B))
    return cov


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--baseline", type=int, default=5_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    dl, dr = gentle_log(a.samples, B)
    t_vec: list[float] = []
    t_loop: list[float] = []
    for _ in range(a.repeat):
        t = time.perf_counter()
        r = classical_predict(dl, dr, B, KL, KR)
        t_vec.append(time.perf_counter() - t)
        t = time.perf_counter()
        c = loop(dl[: a.baseline], dr[: a.baseline])
        t_loop.append((time.perf_counter() - t) / a.baseline)
    ref = classical_predict(dl[: a.baseline], dr[: a.baseline], B, KL, KR).cov
    assert np.allclose(c, ref, rtol=1e-12, atol=0), "vectorized and loop disagree"
    del r
    res = {
        "samples": a.samples,
        "vectorized_s": statistics.median(t_vec),
        "loop_us_per_move": statistics.median(t_loop) * 1e6,
    }
    res["loop_s_scaled"] = res["loop_us_per_move"] * 1e-6 * a.samples
    res["speedup"] = res["loop_s_scaled"] / res["vectorized_s"]
    if a.json:
        print(json.dumps(res))
        return
    print(f"classical_predict, {a.samples} moves: {res['vectorized_s']:.3f} s (target <= 1 s)")
    print(
        f"move-by-move loop: {res['loop_us_per_move']:.1f} us a move -> "
        f"{res['loop_s_scaled']:.1f} s scaled; speed-up {res['speedup']:.0f}x "
        f"(medians of {a.repeat}, interleaved)"
    )


if __name__ == "__main__":
    main()

"""Benchmark: one ``OdometryEstimator.update`` against the bare float maths of one sample.

The reference is the same computation written as lean Python here: counts to distances,
the exact arc, the 14 arc moments by a short Horner series (fixed length), eq. 25 and
``P <- T P T^T + U`` on six floats, the twist; no checks, no counter wrap-around, no
object. It is what a pure-Python update cannot go below by much. Both are timed in the
same run, interleaved in short rounds (``--updates`` calls each) so that a burst of other
load hits both alike; medians over ``--repeat`` rounds of CPU time (``time.process_time``).

    python benchmarks/bench_online.py [--updates 1000] [--repeat 61] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

from odokit import DiffDrive, WheelNoise
from odokit.core._moments import MOMENT_NAMES, SERIES
from odokit.core.online import OdometryEstimator

ROBOT = DiffDrive(0.2, 0.084, 0.085, 2796.8)
K_L, K_R = 1e-3, 2e-3
_ROWS = [[float(c) for c in SERIES[n][1][:5]] for n in MOMENT_NAMES]  # 5 terms: |a| < 0.01
_ODD = [SERIES[n][0] for n in MOMENT_NAMES]


def bare_update(state: list[float], dtl: int, dtr: int, dt: float) -> None:
    """x, y, theta, six covariance components, v, omega: one sample, plain floats."""
    b = ROBOT.wheel_base
    dl, dr = dtl * ROBOT.left_distance_per_tick, dtr * ROBOT.right_distance_per_tick
    x, y, th, xx, xy, xt, yy, yt, tt = state[:9]
    ds, a = 0.5 * (dl + dr), (dr - dl) / b
    h = 0.5 * a
    chord = ds * (math.sin(h) / h if h else 1.0)
    dx, dy = chord * math.cos(th + h), chord * math.sin(th + h)
    a2 = a * a
    m = []
    for row, odd in zip(_ROWS, _ODD, strict=True):
        v = row[4]
        for c in (row[3], row[2], row[1], row[0]):
            v = v * a2 + c
        m.append(v * a if odd else v)
    ql, qr = K_L * K_L * abs(dl), K_R * K_R * abs(dr)
    q_ss, q_st, q_tt = 0.25 * (ql + qr), (qr - ql) / (2 * b), (ql + qr) / (b * b)
    qd, qdd = q_st * ds, q_tt * ds * ds
    bxx = q_ss * m[0] - 2.0 * qd * m[8] + qdd * m[12]
    bxy = q_ss * m[2] + qd * (m[7] - m[10]) - qdd * m[13]
    bxt = q_st * m[3] - q_tt * ds * m[6]
    byy = q_ss * m[1] + 2.0 * qd * m[9] + qdd * m[11]
    byt = q_st * m[4] + q_tt * ds * m[5]
    c, s = math.cos(th), math.sin(th)
    xt2, yt2 = xt - dy * tt, yt + dx * tt
    state[:] = [
        x + dx,
        y + dy,
        th + a,
        xx - dy * (xt + xt2) + c * c * bxx - 2 * c * s * bxy + s * s * byy,
        xy - dy * yt + dx * xt2 + c * s * (bxx - byy) + (c * c - s * s) * bxy,
        xt2 + c * bxt - s * byt,
        yy + dx * (yt + yt2) + s * s * bxx + 2 * c * s * bxy + c * c * byy,
        yt2 + s * bxt + c * byt,
        tt + q_tt,
        ds / dt,
        a / dt,
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--updates", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=61)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    n = a.updates
    est = OdometryEstimator(ROBOT, WheelNoise(K_L, K_R), counter_bits=16)
    est.update(0.0, 0, 0)
    state = [0.0] * 11
    t_est: list[float] = []
    t_bare: list[float] = []
    k = 0
    for _ in range(a.repeat):
        t = time.process_time()
        for i in range(k + 1, k + n + 1):
            est.update(0.01 * i, (30 * i) % 65536, (33 * i) % 65536)
        t_est.append((time.process_time() - t) / n)
        t = time.process_time()
        for _ in range(n):
            bare_update(state, 30, 33, 0.01)
        t_bare.append((time.process_time() - t) / n)
        k += n
    res = {
        "update_us": statistics.median(t_est) * 1e6,
        "bare_float_maths_us": statistics.median(t_bare) * 1e6,
    }
    res["ratio"] = res["update_us"] / res["bare_float_maths_us"]
    if a.json:
        print(json.dumps(res))
        return
    print(f"OdometryEstimator.update (16-bit counters): {res['update_us']:.1f} us (target <= 10)")
    print(f"bare float maths of one sample:            {res['bare_float_maths_us']:.1f} us")
    print(f"ratio: {res['ratio']:.2f} (medians of {a.repeat} x {n} updates, interleaved)")


if __name__ == "__main__":
    main()

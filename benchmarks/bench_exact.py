"""Benchmark: exact_moments, numpy and compiled, against a bare compiled limit, 10 and 1000 moves.

For each path length N (random moves of 0.5-3 m per wheel, B = 0.4 m, k = 0.01, the
default 18 levels) it times ``exact_moments(..., engine="numpy")``, ``engine="numba"``
and the *limit*: the same maths (partition by the 9 x 9 Gauss-Hermite and 12-node
Gauss-Legendre rules, ``levels`` doublings, composition, for ``levels`` and ``levels - 1``,
Richardson's step) written here as one bare compiled loop, specialised to the benchmark's
paths (every partition turns by less than 1 rad), without input checks, PSD projection,
error estimate or result object. Candidates are interleaved in the same run (medians of
``--repeat`` rounds, ``100 / N`` times as many for short paths, after a warm-up call
of each); on a shared machine the ratios, not the
seconds, are what to compare.

The targets are 1 ms for 10 moves and 40 ms for 1000 on the machine where a compiled port
of the same algorithm ran 0.55 ms and 20 ms; here they are read as ratios to the limit
timed beside it: compiled / limit <= 1 / 0.55 = 1.82 (10 moves) and <= 40 / 20 = 2.0
(1000 moves).

    python benchmarks/bench_exact.py [--sizes 10,1000] [--repeat 7] [--json]
"""

from __future__ import annotations

import argparse
import cmath
import json
import math
import statistics
import time
from collections.abc import Callable

import numpy as np
from numba import njit

from odokit.core._special import SINC_COEFFICIENTS
from odokit.core.exact import exact_moments

B, K, LEVELS = 0.4, 0.01, 18
TARGET_MS = {10: 1.0, 1000: 40.0}  # the brief's targets ...
PORT_MS = {10: 0.55, 1000: 20.0}  # ... and a compiled port's times on the same machine
GH_X, GH_W = np.polynomial.hermite_e.hermegauss(9)
W = np.outer(GH_W, GH_W) / (2 * np.pi)
GL_S, GL_W = np.polynomial.legendre.leggauss(12)
GL_S, GL_W = 0.5 * (GL_S + 1.0), 0.5 * GL_W


@njit(cache=False)
def _sinc(h, c):  # type: ignore[no-untyped-def]
    if abs(h) >= 1.0:
        return math.sin(h) / h
    out = c[c.shape[0] - 1]
    for t in range(c.shape[0] - 2, -1, -1):
        out = out * h * h + c[t]
    return out


@njit(cache=False)
def _compose(a, b):  # type: ignore[no-untyped-def]
    e1 = cmath.exp(complex(-a[2] / 2, a[1]))
    e2 = cmath.exp(complex(-2 * a[2], 2 * a[1]))
    em = math.expm1(-a[2])
    d2 = cmath.exp(complex(-a[2], 2 * a[1])) * em
    f1 = cmath.exp(complex(-b[2] / 2, b[1]))
    m = b[0]
    return (
        a[0] + e1 * m,
        a[1] + b[1],
        a[2] + b[2],
        a[3] + 2 * (m.conjugate() * a[6]).real - abs(m) ** 2 * em + b[3],
        a[4] + 2 * m * a[7] + m * m * d2 + e2 * b[4],
        a[5] + m * 1j * a[2] * e1 + e1 * b[5],
        f1.conjugate() * (a[6] - m * em) + b[6],
        f1 * (a[7] + m * d2) + e2 * b[7],
    )


@njit(cache=False)
def _partition(ds, a, q00, q01, q11, gx, w, gs, gw, c, dz):  # type: ignore[no-untyped-def]
    d = math.hypot(0.5 * (q00 - q11), q01)
    big = 0.5 * (q00 + q11) + d
    small = max((q00 * q11 - q01 * q01) / big, 0.0) if big > 0.0 else 0.0
    ex, ey = (0.5 * (q00 - q11) + d, q01) if q00 >= q11 else (q01, d - 0.5 * (q00 - q11))
    nrm = math.hypot(ex, ey) if big > 0.0 else 1.0
    s00, s10 = ex / nrm * math.sqrt(big), ey / nrm * math.sqrt(big)
    s01, s11 = -ey / nrm * math.sqrt(small), ex / nrm * math.sqrt(small)
    n = gx.shape[0]
    dz[:, :] = 0.0
    r = np.empty(n, dtype=np.complex128)
    for k in range(gs.shape[0]):  # the chord deviation, e^{i du s / 2} separable
        ea = gw[k] * cmath.exp(1j * a * gs[k]) * 2j * ds
        for j in range(n):
            r[j] = cmath.exp(0.5j * gs[k] * s11 * gx[j])
        for i in range(n):
            p = cmath.exp(0.5j * gs[k] * s10 * gx[i])
            for j in range(n):
                e = p * r[j]
                dz[i, j] += ea * e.imag * e
    mdz = 0j
    for i in range(n):
        for j in range(n):
            t = a + s10 * gx[i] + s11 * gx[j]
            dz[i, j] += (s00 * gx[i] + s01 * gx[j]) * _sinc(0.5 * t, c) * cmath.exp(0.5j * t)
            mdz += w[i, j] * dz[i, j]
    czc, czz, czt, a1, a2 = 0.0, 0j, 0j, 0j, 0j
    ea = cmath.exp(1j * a)
    for i in range(n):
        for j in range(n):
            z, x = dz[i, j] - mdz, s10 * gx[i] + s11 * gx[j]
            de = ea * 2j * math.sin(0.5 * x) * cmath.exp(0.5j * x)
            czc += w[i, j] * (z.real**2 + z.imag**2)
            czz, czt = czz + w[i, j] * z * z, czt + w[i, j] * z * x
            a1, a2 = a1 + w[i, j] * z * de.conjugate(), a2 + w[i, j] * z * de
    mz = ds * _sinc(0.5 * a, c) * cmath.exp(0.5j * a) + mdz
    return (mz, a, q11, czc, czz, czt, a1, a2)


@njit(cache=False)
def _limit(dl, dr, b, k, levels, gx, w, gs, gw, c, out):  # type: ignore[no-untyped-def]
    dz = np.empty((gx.shape[0], gx.shape[0]), dtype=np.complex128)
    for r in range(2):
        lv = levels - r
        m = (0j, 0.0, 0.0, 0.0, 0j, 0j, 0j, 0j)
        for i in range(dl.shape[0]):
            ql, qr = k * k * abs(dl[i]) / 2.0**lv, k * k * abs(dr[i]) / 2.0**lv
            ds, a = 0.5 * (dl[i] + dr[i]) / 2.0**lv, (dr[i] - dl[i]) / (b * 2.0**lv)
            q = ((ql + qr) / 4, (qr - ql) / (2 * b), (ql + qr) / (b * b))
            seg = _partition(ds, a, q[0], q[1], q[2], gx, w, gs, gw, c, dz)
            for _ in range(lv):
                seg = _compose(seg, seg)
            m = _compose(m, seg)
        czc, czz, czt = m[3], m[4], m[5]
        v = (m[0].real, m[0].imag, m[1], 0.5 * (czc + czz.real), 0.5 * (czc - czz.real))
        for j in range(5):
            out[r, j] = v[j]
        out[r, 5], out[r, 6], out[r, 7], out[r, 8] = 0.5 * czz.imag, czt.real, czt.imag, m[2]
    for j in range(9):
        out[0, j] = 2 * out[0, j] - out[1, j]


def limit(dl: np.ndarray, dr: np.ndarray) -> np.ndarray:
    """x, y, theta, xx, yy, xy, xt, yt, tt of the Richardson result (its first row)."""
    out = np.empty((2, 9))
    _limit(dl, dr, B, K, LEVELS, GH_X, W, GL_S, GL_W, SINC_COEFFICIENTS, out)
    first: np.ndarray = out[0]
    return first


def moves(n: int) -> tuple[np.ndarray, np.ndarray]:
    mv = np.random.default_rng(0).uniform(0.5, 3.0, size=(n, 2))
    return mv[:, 0].copy(), mv[:, 1].copy()


def check(dl: np.ndarray, dr: np.ndarray) -> float:
    """Largest relative difference of the limit's moments to exact_moments' (a sanity
    check that the limit computes the same thing)."""
    r = exact_moments(dl, dr, B, K, K, engine="numba")
    c = r.cov
    ref = np.array([*r.pose, c[0, 0], c[1, 1], c[0, 1], c[0, 2], c[1, 2], c[2, 2]])
    got = limit(dl, dr)
    scale = np.array([*[np.abs(r.pose).max()] * 3, *[np.abs(c).max()] * 6])
    return float(np.max(np.abs(got - ref) / scale))


def run_size(n: int, repeat: int) -> dict[str, float]:
    dl, dr = moves(n)
    runs: dict[str, Callable[[], object]] = {
        "numpy": lambda: exact_moments(dl, dr, B, K, K, engine="numpy"),
        "numba": lambda: exact_moments(dl, dr, B, K, K, engine="numba"),
        "limit": lambda: limit(dl, dr),
    }
    for fn in runs.values():  # warm-up: numba's cache load / compilation, not timed
        fn()
    times: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeat * max(1, 100 // n)):  # interleaved: each round runs all three
        for k, fn in runs.items():
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    med = {k: statistics.median(v) for k, v in times.items()}
    ratio = med["numba"] / med["limit"]
    allowed = TARGET_MS[n] / PORT_MS[n] if n in TARGET_MS else math.nan
    return {
        "n": n,
        **{f"{k}_ms": v * 1e3 for k, v in med.items()},
        "numba_over_limit": ratio,
        "numpy_over_numba": med["numpy"] / med["numba"],
        "allowed_over_limit": allowed,
        "met": bool(ratio <= allowed),
        "limit_vs_exact_moments": check(dl, dr),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,1000")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    rows = [run_size(int(float(s)), a.repeat) for s in a.sizes.split(",")]
    if a.json:
        print(json.dumps(rows))
        return
    print("    N  numpy ms  numba ms  limit ms | numba/limit  target  met | numpy/numba")
    for r in rows:
        met = "yes" if r["met"] else "NO"
        print(
            f"{r['n']:>5} {r['numpy_ms']:9.2f} {r['numba_ms']:9.3f} {r['limit_ms']:9.3f} |"
            f" {r['numba_over_limit']:11.2f} {r['allowed_over_limit']:7.2f} {met:>4}"
            f" | {r['numpy_over_numba']:11.0f}   (limit = exact_moments to"
            f" {r['limit_vs_exact_moments']:.0e})"
        )
    print(
        "targets: 1 ms (10 moves) and 40 ms (1000) where a compiled port ran 0.55 / 20 ms,"
        f" i.e. numba/limit <= 1.82 / 2.0 (medians of {a.repeat}, interleaved)"
    )


if __name__ == "__main__":
    main()

"""Benchmark: ``odokit dead-reckon`` on a 10^6-row CSV log against the I/O floor beside it.

The target (docs/performance.md): the whole command, a process from start to exit, takes
at most 1.3x the **I/O floor** measured in the same run: a process that reads a CSV of the
log's size and shape and writes a CSV of the output's size and shape with pyarrow
(``pyarrow.csv.read_csv`` + ``pyarrow.csv.write_csv``, multi-threaded C++, shortest
round-trip floats), its start-up and ``import pyarrow`` included, the making of its random
table not. The two are run interleaved, ``--repeat`` times each; medians, and the ratio
of the medians. Needs pyarrow for the floor (``pip install pyarrow``; odokit does not).

The second part is the library call the command is built on: ``dead_reckon`` with the
covariance at every sample against the per-sample recursion in a Python loop (timed on
``--baseline-samples`` samples and scaled linearly).

    python benchmarks/bench_dead_reckon.py [--rows 1000000] [--repeat 5] [--json]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np
from _timing import gentle_log, median_time

from odokit import DiffDrive, WheelNoise, dead_reckon
from odokit.io.robot_file import write_robot

TARGET = 1.3

# the floor: read the log, write a table of the output's shape (its making not timed)
FLOOR = """
import sys, time
t0 = time.perf_counter()
import numpy as np, pyarrow as pa, pyarrow.csv as pc
rows, cols = int(sys.argv[3]), int(sys.argv[4])
t1 = time.perf_counter()
x = np.random.default_rng(1).standard_normal((cols, rows))
table = pa.table({f"c{j}": x[j] for j in range(cols)})
t2 = time.perf_counter()
log = pc.read_csv(sys.argv[1])
assert log.num_rows == rows
pc.write_csv(table, sys.argv[2])
print(t2 - t1, time.perf_counter() - t2)
"""


def write_log(path: Path, rows: int) -> None:
    """A log as ``odokit example-data`` writes them: ``t`` at 20 Hz (%.6f), tick increments."""
    rng = np.random.default_rng(0)
    t = np.arange(rows) * 0.05
    ticks = np.clip(np.rint(20 + 8 * rng.standard_normal((rows, 2))), -100, 200).astype(int)
    with path.open("w") as fh:
        fh.write("t,ticks_left,ticks_right\n")
        for i in range(0, rows, 100_000):
            part = zip(t[i : i + 100_000].tolist(), ticks[i : i + 100_000].tolist(), strict=True)
            fh.write("".join(f"{a:.6f},{lr[0]},{lr[1]}\n" for a, lr in part))


def run_command(log: Path, robot: Path, out: Path) -> float:
    """Wall time of the whole ``odokit dead-reckon`` process, s."""
    argv = [sys.executable, "-m", "odokit", "dead-reckon", str(log), "--robot", str(robot)]
    t = time.perf_counter()
    subprocess.run([*argv, "-o", str(out), "--force"], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def run_floor(log: Path, out: Path, rows: int, cols: int) -> tuple[float, float]:
    """Wall time of the floor process less the making of its table, and its read + write."""
    t = time.perf_counter()
    res = subprocess.run(
        [sys.executable, "-c", FLOOR, str(log), str(out), str(rows), str(cols)],
        check=True,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t
    making, io_s = (float(v) for v in res.stdout.split())
    return wall - making, io_s


def floor_ratio(rows: int, repeat: int) -> dict[str, float | bool]:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        log, robot, out = d / "log.csv", d / "robot.toml", d / "out.csv"
        write_log(log, rows)
        write_robot(robot, DiffDrive(0.2, 0.084, 0.084, 2796.8), WheelNoise(2e-3, 2e-3))
        run_command(log, robot, out)  # warm-up: the page cache, numba's cache
        cmd, floor, floor_io = [], [], []
        for _ in range(repeat):  # interleaved
            cmd.append(run_command(log, robot, out))
            f, f_io = run_floor(log, d / "floor.csv", rows, 10)
            floor.append(f)
            floor_io.append(f_io)
        sizes = (os.path.getsize(log), os.path.getsize(out), os.path.getsize(d / "floor.csv"))
    ratio = statistics.median(cmd) / statistics.median(floor)
    return {
        "rows": rows,
        "log_bytes": sizes[0],
        "output_bytes": sizes[1],
        "floor_output_bytes": sizes[2],
        "command_s": statistics.median(cmd),
        "floor_s": statistics.median(floor),
        "floor_read_write_s": statistics.median(floor_io),
        "ratio": ratio,
        "ratio_per_pair": statistics.median(c / f for c, f in zip(cmd, floor, strict=True)),
        "met": ratio <= TARGET,
    }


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


def library_speedup(n: int, m: int, repeat: int) -> dict[str, float]:
    b = 0.3
    dl, dr = gentle_log(n, b)
    times = {}
    for engine in ("numpy", "numba"):
        dead_reckon(dl[:1000], dr[:1000], b, 0.01, 0.012, engine=engine)  # warm-up
        times[engine] = median_time(
            partial(dead_reckon, dl, dr, b, 0.01, 0.012, engine=engine), repeat
        )
    t_base_part = median_time(lambda: baseline_loop(dl[:m], dr[:m], b, 0.01, 0.012), 3)
    return {
        "dead_reckon_numpy_s": times["numpy"],
        "dead_reckon_s": times["numba"],
        "baseline_per_sample_us": 1e6 * t_base_part / m,
        "baseline_s_scaled": t_base_part * n / m,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline-samples", type=int, default=20_000)
    ap.add_argument("--no-library", action="store_true", help="only the command vs the floor")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if importlib.util.find_spec("pyarrow") is None:
        sys.exit("the I/O floor needs pyarrow: pip install pyarrow")
    res: dict[str, float | bool] = dict(floor_ratio(a.rows, a.repeat))
    if not a.no_library:
        res |= library_speedup(a.rows, a.baseline_samples, a.repeat)
    if a.json:
        print(json.dumps(res))
        return
    print(
        f"odokit dead-reckon, {a.rows:,}-row CSV log to CSV (medians of {a.repeat}, interleaved):"
    )
    print(f"  command (whole process): {res['command_s']:.2f} s")
    print(
        f"  I/O floor (pyarrow read + write, whole process): {res['floor_s']:.2f} s "
        f"(read + write alone {res['floor_read_write_s']:.2f} s)"
    )
    print(
        f"  sizes: log {res['log_bytes'] / 1e6:.0f} MB, output {res['output_bytes'] / 1e6:.0f} MB"
        f" (floor's {res['floor_output_bytes'] / 1e6:.0f} MB)"
    )
    met = "met" if res["met"] else "NOT met"
    print(f"  ratio {res['ratio']:.2f}x the floor (target <= {TARGET}x: {met})")
    if not a.no_library:
        n, base = a.rows, res["baseline_s_scaled"]
        print(f"dead_reckon, covariance at every sample, N = {n:,}:")
        print(f"  engine='numba' (odokit[fast]): {res['dead_reckon_s'] * 1e3:.0f} ms")
        print(f"  engine='numpy' (no compiled code): {res['dead_reckon_numpy_s'] * 1e3:.0f} ms")
        print(
            f"  per-sample recursion in a Python loop: {res['baseline_per_sample_us']:.1f} "
            f"us/sample -> {base:.1f} s for N (numba {base / res['dead_reckon_s']:.0f}x, "
            f"numpy {base / res['dead_reckon_numpy_s']:.0f}x)"
        )


if __name__ == "__main__":
    main()

"""Benchmark: ``odokit filter`` on a long log with fixes, against ``odokit dead-reckon``.

The log: ``--rows`` rows at 20 Hz (tick increments and a ground truth beside them), a fix
every ``--every`` rows, half of them pose fixes and half position fixes, each between two
rows (the row's arc split there). The limit measured beside it is ``odokit dead-reckon``
on the same log: the same reading, engine and writing, without the fixes; ``filter`` is
that plus one engine call and one correction per fix. Both run as fresh processes,
interleaved, medians of ``--repeat`` runs (wall time); peak memory (max RSS of the child)
at ``--rows`` and at ten times as many rows tells whether memory stays flat.
Also times ``PoseEKF.update``, ``PoseEKF.correct`` and building a ``Fix`` against
the bare float maths of one sample (``bench_online.bare_update``), interleaved.

    python benchmarks/bench_filter.py [--rows 100000] [--every 100] [--repeat 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_online import K_L, K_R, ROBOT, bare_update

from odokit import WheelNoise
from odokit.core.ekf import Fix, PoseEKF

BIN = Path(sys.executable).parent
ROBOT_TOML = (
    "wheel_base = 0.2\nleft_diameter = 0.084\nright_diameter = 0.085\nticks_per_rev = 2796.8\n"
    f"[noise]\nk_left = {K_L}\nk_right = {K_R}\n"
)


def write_inputs(folder: Path, rows: int, every: int) -> tuple[Path, Path]:
    rng = np.random.default_rng(0)
    t = 0.05 * np.arange(1, rows + 1)
    tl = np.round(90 + 10 * rng.standard_normal(rows))
    tr = np.round(95 + 10 * rng.standard_normal(rows))
    gt = np.zeros((rows, 3))
    log = folder / f"log{rows}.csv"
    table = np.column_stack((t, tl, tr, gt))
    np.savetxt(log, table, fmt="%.10g", delimiter=",", comments="",
               header="t,ticks_left,ticks_right,gt_x,gt_y,gt_theta")  # fmt: skip
    fixes = folder / f"fixes{rows}.csv"
    with fixes.open("w") as fh:
        fh.write("t,x,y,theta,var_x,var_y,var_theta\n")
        for j, k in enumerate(range(every, rows, every)):
            tf = 0.5 * (t[k - 1] + t[k])
            theta = "0.1,1e-4,1e-4,1e-3" if j % 2 else ",1e-4,1e-4,"
            fh.write(f"{tf},{0.01 * k},0.0,{theta}\n")
    return log, fixes


def run(cmd: list[str]) -> tuple[float, float]:
    """Wall time (s) and the child's peak RSS (MB) of one fresh process."""
    code = (
        "import resource, subprocess, sys, time; t = time.perf_counter(); "
        "subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL); "
        "w = time.perf_counter() - t; "
        "print(w, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)"
    )
    out = subprocess.run([sys.executable, "-c", code, *cmd], capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(out.stderr)
    w, mb = out.stdout.split()
    return float(w), float(mb)


def commands(folder: Path, log: Path, fixes: Path) -> dict[str, list[str]]:
    robot = folder / "robot.toml"
    exe = str(BIN / "odokit")
    return {
        "filter": [exe, "filter", str(log), "--robot", str(robot), "--fixes", str(fixes),
                   "-o", str(folder / "f.csv"), "--force", "--no-progress"],
        "dead-reckon": [exe, "dead-reckon", str(log), "--robot", str(robot),
                        "-o", str(folder / "d.csv"), "--force", "--no-progress"],
    }  # fmt: skip


def online(repeat: int, n: int = 200) -> dict[str, float]:
    """Median CPU times of PoseEKF.update, of building a Fix, of PoseEKF.correct (a fix at
    the state's time, applied at once) and of the bare float maths of one sample, us."""
    f = PoseEKF(ROBOT, WheelNoise(K_L, K_R))
    f.update(0.0, 0, 0)
    z, c = np.array([0.1, 0.0, 0.1]), np.diag([1e-4, 1e-4, 1e-3])
    state = [0.0] * 11
    keys = ("update_us", "fix_us", "correct_us", "bare_us")
    res: dict[str, list[float]] = {key: [] for key in keys}
    k = 0
    for _ in range(repeat * 10):
        t0 = time.process_time()
        for i in range(k + 1, k + n + 1):
            f.update(0.01 * i, 30 * i, 33 * i)
        t1 = time.process_time()
        tf = 0.01 * (k + n)
        fixes = [Fix(tf, z, c) for _ in range(n)]
        t2 = time.process_time()
        for fix in fixes:
            f.correct(fix)
        t3 = time.process_time()
        for _ in range(n):
            bare_update(state, 30, 33, 0.01)
        t4 = time.process_time()
        k += n
        for key, v in zip(keys, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            res[key].append(v / n * 1e6)
    return {key: statistics.median(v) for key, v in res.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=100_000)
    ap.add_argument("--every", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    res: dict[str, float] = online(a.repeat)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "robot.toml").write_text(ROBOT_TOML)
        cmds = commands(folder, *write_inputs(folder, a.rows, a.every))
        times: dict[str, list[float]] = {k: [] for k in cmds}
        peak: dict[str, float] = {}
        for _ in range(a.repeat):  # interleaved
            for name, cmd in cmds.items():
                w, mb = run(cmd)
                times[name].append(w)
                peak[name] = mb
        big = commands(folder, *write_inputs(folder, 10 * a.rows, a.every))
        peak_big = run(big["filter"])[1]
    res |= {f"{k}_s": statistics.median(v) for k, v in times.items()}
    res |= {"filter_peak_mb": peak["filter"], "filter_peak_mb_10x_rows": peak_big}
    res["filter_over_dead_reckon"] = res["filter_s"] / res["dead-reckon_s"]
    if a.json:
        print(json.dumps(res))
        return
    print(f"PoseEKF.update {res['update_us']:.1f} us, correct {res['correct_us']:.1f} us, "
          f"Fix(...) {res['fix_us']:.1f} us; bare float maths of one sample "
          f"{res['bare_us']:.1f} us (targets <= 10, <= 15 where that is 6.2)")  # fmt: skip
    print(f"odokit filter, {a.rows} rows, a fix every {a.every}: {res['filter_s']:.2f} s "
          f"(dead-reckon of the same log: {res['dead-reckon_s']:.2f} s, ratio "
          f"{res['filter_over_dead_reckon']:.2f}); peak {peak['filter']:.0f} MB, "
          f"{peak_big:.0f} MB at {10 * a.rows} rows")  # fmt: skip
    print("target: filter <= 1.5 s at 10^5 rows, flat memory")


if __name__ == "__main__":
    main()

"""Benchmark: start-up of the command line, against a bare interpreter measured beside it.

Each command is run as a fresh process ``--repeat`` times (hyperfine style), interleaved
with ``python -c pass`` (the interpreter's own start-up, the floor no Python CLI goes
below) and ``python -c "import numpy"``; medians. Also checks which heavy modules each
command imported (``-X importtime``): ``--help`` must not import numpy.

As an installed package runs (``odokit --help`` builds only the list of commands, ``odokit
CMD --help`` that command's parser, :func:`odokit.cli.build_parser`), with compiled
bytecode: the children write and reuse their ``.pyc`` files under a temporary
``PYTHONPYCACHEPREFIX`` (warmed up once, so the checkout
stays clean), even where ``PYTHONDONTWRITEBYTECODE`` is set, which would otherwise make
every start-up compile every module it imports.
Targets: ``odokit --help`` <= 60 ms (the last line says whether the run met it, with the
ratio to the floor of the same run); commands import only what they need.

    python benchmarks/bench_startup.py [--repeat 20] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

BIN = Path(sys.executable).parent
COMMANDS = {
    "python -c pass": [sys.executable, "-c", "pass"],
    "python -c 'import numpy'": [sys.executable, "-c", "import numpy"],
    "python -c 'import odokit'": [sys.executable, "-c", "import odokit"],
    "odokit --help": [str(BIN / "odokit"), "--help"],
    "python -m odokit --help": [sys.executable, "-m", "odokit", "--help"],
    "odokit dead-reckon --help": [str(BIN / "odokit"), "dead-reckon", "--help"],
    # what --help did before (0.2): every command's module imported and parser built
    "every parser built": [
        sys.executable,
        "-c",
        "from odokit.cli import build_parser; print(build_parser().format_help())",
    ],
    "odokit predict": [
        str(BIN / "odokit"),
        *"predict --wheel-base 0.4 --k-left 0.003 --k-right 0.002 --move 3,1 --json".split(),
    ],
}
HEAVY = ("numpy", "scipy", "numba", "matplotlib")
TARGET = "odokit --help"
TARGET_MS = 60.0


def child_env(cache: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return env | {"PYTHONPYCACHEPREFIX": cache}


def imported(cmd: list[str], env: dict[str, str]) -> list[str]:
    """The heavy packages a command imports."""
    env = dict(env, PYTHONPROFILEIMPORTTIME="1")
    err = subprocess.run(cmd, capture_output=True, text=True, env=env).stderr
    names = {ln.split("|")[-1].strip() for ln in err.splitlines() if ln.startswith("import time")}
    return [h for h in HEAVY if h in names]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    times: dict[str, list[float]] = {k: [] for k in COMMANDS}
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "check": True}
    with tempfile.TemporaryDirectory() as cache:
        env = child_env(cache)
        for cmd in COMMANDS.values():  # compile once, as an installation does
            subprocess.run(cmd, env=env, **quiet)  # type: ignore[call-overload]
        for _ in range(a.repeat):  # interleaved: one of each per round
            for name, cmd in COMMANDS.items():
                t = time.perf_counter()
                subprocess.run(cmd, env=env, **quiet)  # type: ignore[call-overload]
                times[name].append(time.perf_counter() - t)
        heavy = {name: imported(cmd, env) for name, cmd in COMMANDS.items()}
    floor = statistics.median(times["python -c pass"])
    res: dict[str, dict[str, Any]] = {
        name: {
            "median_ms": statistics.median(v) * 1e3,
            "over_bare_python": statistics.median(v) / floor,
            "imports": heavy[name],
        }
        for name, v in times.items()
    }
    target = res[TARGET]
    target["target_ms"] = TARGET_MS
    target["met"] = target["median_ms"] <= TARGET_MS and not target["imports"]
    if a.json:
        print(json.dumps(res))
        return
    print(f"start-up, median of {a.repeat} fresh processes each (interleaved):")
    for name, r in res.items():
        names = ", ".join(r["imports"]) or "-"
        print(
            f"  {name:28s} {r['median_ms']:6.1f} ms  {r['over_bare_python']:4.2f}x bare python"
            f"  imports: {names}"
        )
    verdict = "met" if target["met"] else "NOT met"
    print(
        f"target: {TARGET} <= {TARGET_MS:.0f} ms, without numpy: {verdict} "
        f"({target['median_ms']:.1f} ms, {target['over_bare_python']:.2f}x the "
        f"{floor * 1e3:.1f} ms of python -c pass measured beside it)"
    )


if __name__ == "__main__":
    main()

"""Ctrl-C and SIGTERM in the middle of a long `odokit dead-reckon` (issue 13, cause 2).

A real process on a large generated log: the signal is sent once the output's temporary
file exists beside the target (the run is writing), and then no output file is left (or
the earlier one is intact), no temporary either, the exit status is 130 (SIGINT) or 143
(SIGTERM) and stderr is one line.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hang_guard import HANG_GUARD_S
from odokit import DiffDrive, WheelNoise
from odokit.io.outputs import CSV_HEADER
from odokit.io.robot_file import write_robot
from odokit.io.trajectories import format_rows

ROWS = 600_000

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGTERM"), reason="POSIX signals")


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("interrupt")
    rng = np.random.default_rng(0)
    table = np.column_stack(
        (np.arange(ROWS) * 0.01, rng.integers(10, 30, ROWS), rng.integers(10, 30, ROWS))
    ).astype(float)
    log = d / "log.csv"
    with log.open("w") as fh:
        fh.write("t,ticks_left,ticks_right\n")
        for i in range(0, ROWS, 100_000):
            fh.write(format_rows(table[i : i + 100_000], ","))
    robot = write_robot(d / "robot.toml", DiffDrive(0.3, 0.1, 0.1, 1000.0), WheelNoise(1e-3, 1e-3))
    return log, robot


def _run_and_signal(argv: list[str], folder: Path, sig: int) -> subprocess.CompletedProcess[str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "odokit", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + HANG_GUARD_S
    while not any(n.startswith(".odokit-tmp-") for n in os.listdir(folder)):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            out, err = proc.communicate()
            pytest.fail(f"dead-reckon never started writing: {proc.returncode} {err}")
        time.sleep(0.01)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=HANG_GUARD_S)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


@pytest.mark.parametrize(
    ("sig", "status", "word"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
)
@pytest.mark.parametrize("earlier", [False, True])
def test_signal_mid_run_leaves_no_partial_output(
    inputs: tuple[Path, Path], tmp_path: Path, sig: int, status: int, word: str, earlier: bool
) -> None:
    log, robot = inputs
    out = tmp_path / "trajectory.csv"
    if earlier:
        out.write_text(CSV_HEADER + "\n0,1,2,3,4,5,6,7,8,9\n")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    argv = ["dead-reckon", str(log), "--robot", str(robot), "-o", str(out), "--no-progress"]
    argv += ["--chunk-rows", "5000"] + (["--force"] if earlier else [])
    res = _run_and_signal(argv, tmp_path, sig)
    assert res.returncode == status, res.stderr
    assert res.stderr == f"odokit: {word}\n"
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


# A stand-in for numba loading a kernel: Python code of a module named numba..., as in
# llvmlite's ctypes callback where an exception raised by a signal handler is lost and the
# process then dies of a segmentation fault (CI saw exit status -11 instead of 130).
_IN_COMPILER = """
import os, signal, sys, time
from odokit.cli._signals import install, in_compiler
restore = install()
fake = {"__name__": "llvmlite.binding.executionengine"}
exec(
    "import os, signal, sys, time\\n"
    "def load(signum, seconds):\\n"
    "    os.kill(os.getpid(), signum)\\n"
    "    end = time.monotonic() + seconds\\n"
    "    while time.monotonic() < end:\\n"
    "        pass\\n"
    "    return sys._getframe()\\n",
    fake,
)
frame = None
try:
    frame = fake["load"](signal.SIG{sig}, 0.3)  # the signal arrives inside the compiler
    time.sleep(5)
except KeyboardInterrupt as exc:
    where = "inside" if frame is None else "after"
    print(f"raised {where} the compiler:", type(exc).__name__)
    print("compiler frame recognised:", in_compiler(frame), in_compiler(sys._getframe()))
    sys.exit(0)
print("never raised")
"""


@pytest.mark.parametrize(("sig", "raised"), [("INT", "KeyboardInterrupt"), ("TERM", "Terminated")])
def test_signal_inside_numba_waits_until_numba_returns(sig: str, raised: str) -> None:
    res = subprocess.run(
        [sys.executable, "-c", _IN_COMPILER.replace("{sig}", sig)],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD_S,
    )
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    assert res.stdout.splitlines() == [
        f"raised after the compiler: {raised}",
        "compiler frame recognised: True False",
    ]

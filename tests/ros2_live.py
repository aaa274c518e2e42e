"""Real rclpy for the tests: the node in a process of its own, a driver in this one.

Every rclpy process here runs in :func:`odokit.io.ros2_dds.loopback_env` (DDS on loopback
and shared memory only, checked by :func:`odokit.io.ros2_dds.check_env` before it starts),
on a domain id of this test run (:data:`DOMAIN_ID`). Waits are bounded only by
:data:`hang_guard.HANG_GUARD_S`.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest

from hang_guard import HANG_GUARD_S
from odokit.io.ros2_dds import check_env, loopback_env


def _domain_id() -> int:
    """One per test run, and under pytest-xdist one per worker of it (workers ``gw0``,
    ``gw1``, ... are children of the run's process; four apart): parallel runs do not meet."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if worker.startswith("gw") and worker[2:].isdigit():
        return 40 + 4 * (os.getppid() % 15) + int(worker[2:]) % 4
    return 40 + 4 * (os.getpid() % 15)


DOMAIN_ID = _domain_id()
NODE = [sys.executable, "-m", "odokit.io.ros2_node"]


def require_rclpy() -> None:
    """Skip unless rclpy and the message packages import (``pip install 'odokit[ros2]'``)."""
    try:
        import nav_msgs.msg  # noqa: F401
        import rclpy  # noqa: F401
        import sensor_msgs.msg  # noqa: F401

        with warnings.catch_warnings():
            # rclpy imports rosidl_generator_py on a publisher's first use, which imports
            # lark, which imports the deprecated sre_parse (lark-parser 0.12): not ours
            warnings.filterwarnings("ignore", "module 'sre_", DeprecationWarning)
            import rosidl_generator_py  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"ROS 2 rclpy is not installed (pip install 'odokit[ros2]'): {exc}")


def tf2_msgs_missing() -> str | None:
    """None when ``tf2_msgs`` imports here (installed, or built by
    :mod:`tf2_msgs_build` and loaded), else why not."""
    try:
        import tf2_msgs.msg
    except ImportError:
        pass
    else:
        return None
    from tf2_msgs_build import ensure_tf2_msgs, load_tf2_msgs

    why = ensure_tf2_msgs()
    if why is not None:
        return why
    load_tf2_msgs()
    import tf2_msgs.msg  # noqa: F401

    return None


def node_env(env: dict[str, str]) -> dict[str, str]:
    """The node's environment: ``env``, with the tf2_msgs built here if it was."""
    from tf2_msgs_build import PREFIX, site_packages, tf2_msgs_env

    if site_packages(PREFIX).is_dir():
        return tf2_msgs_env(env)
    return env


@contextmanager
def dds_env(domain_id: int = DOMAIN_ID) -> Iterator[dict[str, str]]:
    """This process's environment set to :func:`loopback_env` (checked) while inside;
    the environment for rclpy processes started from here."""
    env = loopback_env(domain_id)
    check_env(env)
    saved = dict(os.environ)
    os.environ.clear()
    os.environ.update(env)
    try:
        yield env
    finally:
        os.environ.clear()
        os.environ.update(saved)


def start_node(env: dict[str, str], *args: str) -> subprocess.Popen[str]:
    """``python -m odokit.io.ros2_node ARGS`` in ``env`` (checked loopback-only)."""
    check_env(env)
    return subprocess.Popen(
        [*NODE, *args], env=node_env(env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def stop(proc: subprocess.Popen[str]) -> tuple[int, str, str]:
    """SIGINT (the node logs its counts and exits 0); exit status, stdout, stderr."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=HANG_GUARD_S)
    return proc.returncode, out, err


def spin_until(
    executor: Any, done: Callable[[], bool], proc: subprocess.Popen[str] | None = None
) -> None:
    """Spin ``executor`` until ``done()``; fail if ``proc`` exits or the hang guard passes."""
    end = time.monotonic() + HANG_GUARD_S
    while not done():
        if proc is not None and proc.poll() is not None:
            _, err = proc.communicate()
            pytest.fail(f"the node exited with {proc.returncode}: {err[-2000:]}")
        if time.monotonic() > end:  # a hang guard, not a time limit
            pytest.fail("gave up waiting (hang guard)")
        executor.spin_once(timeout_sec=0.05)


def sockets(pid: int) -> list[tuple[str, str, int]]:
    """The IPv4/IPv6 UDP and TCP sockets of process ``pid``: (protocol, local address,
    local port), from /proc (Linux)."""
    import ipaddress

    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for proto in ("udp", "udp6", "tcp", "tcp6"):
        path = Path(f"/proc/{pid}/net/{proto}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            f = line.split()
            if f[9] not in inodes:
                continue
            hexaddr, hexport = f[1].split(":")
            raw = bytes.fromhex(hexaddr)
            # /proc prints each 32-bit word in host (little-endian) order
            words = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
            out.append((proto, str(ipaddress.ip_address(words)), int(hexport, 16)))
    return out

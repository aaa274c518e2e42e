"""The ROS 2 node's cost per JointState message, against a bare rclpy relay in the same run.

Three processes on one DDS domain kept on this machine (odokit.io.ros2_dds.loopback_env):
this driver publishes ``sensor_msgs/JointState`` at ``--rate`` Hz (1 kHz) for
``--seconds`` (10 s); ``odokit node`` (``no_tf``) and a relay (this file with ``--relay``:
takes each JointState, copies its stamp into an Odometry built once, publishes it) both
subscribe to them; the driver receives both Odometry streams. Reported: messages received
of those sent (dropped), each one's callback time (its own ``perf_counter`` around the
callback, median and mean) and publish-to-receive latency (median, 99th percentile), and
the ratios node / relay. Ratios, not absolute times: the machine sets those.

    python benchmarks/bench_node.py [--rate 1000] [--seconds 10]

Needs the extra ``ros2`` (pip install 'odokit[ros2]').
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from odokit.io.ros2_dds import check_env, loopback_env

DOMAIN_ID = 20 + os.getpid() % 20


def relay() -> int:
    """The baseline node: JointState in, a prebuilt Odometry with the stamp out."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("bench_relay")
    qos = QoSProfile(depth=100)
    pub = node.create_publisher(Odometry, "relay/odom", qos)
    out = Odometry()
    out.header.frame_id, out.child_frame_id = "odom", "base_link"
    times: list[int] = []

    def on_joint_state(msg: Any) -> None:
        t0 = time.perf_counter_ns()
        out.header.stamp = msg.header.stamp
        pub.publish(out)
        times.append(time.perf_counter_ns() - t0)

    node.create_subscription(JointState, "joint_states", on_joint_state, qos)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    cb = np.array(times or [0]) / 1e3
    print(
        f"relay: received {len(times)}, callback_us_mean {cb.mean():.2f}, "
        f"callback_us_median {np.median(cb):.2f}",
        file=sys.stderr,
        flush=True,
    )
    return 0


def _callback(log: str, who: str) -> dict[str, float]:
    line = [ln for ln in log.splitlines() if f"{who}:" in ln][-1]
    return {k: float(v) for k, v in re.findall(r"(\w+) ([\d.]+)", line.split(f"{who}:", 1)[1])}


def _robot(folder: Path) -> Path:
    from odokit.core.error_model import WheelNoise
    from odokit.core.robot import DiffDrive
    from odokit.io.robot_file import write_robot

    return write_robot(
        folder / "robot.toml", DiffDrive(0.3, 0.1, 0.1, 1000), WheelNoise(2e-3, 2e-3)
    )


def drive(rate: float, seconds: float) -> dict[str, Any]:
    env = loopback_env(DOMAIN_ID)
    check_env(env)
    os.environ.clear()
    os.environ.update(env)
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile
    from sensor_msgs.msg import JointState

    tmp = Path(tempfile.mkdtemp(prefix="bench_node_"))
    node_cmd = [sys.executable, "-m", "odokit.io.ros2_node", "--robot", str(_robot(tmp)),
                "--ros-args", "-p", "report_period:=0.0", "-p", "no_tf:=true"]  # fmt: skip
    procs = {
        "odokit node": subprocess.Popen(node_cmd, env=env, stderr=subprocess.PIPE, text=True),
        "relay": subprocess.Popen(
            [sys.executable, __file__, "--relay"], env=env, stderr=subprocess.PIPE, text=True
        ),
    }
    rclpy.init()
    node = rclpy.create_node("bench_driver")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    qos = QoSProfile(depth=100)
    pub = node.create_publisher(JointState, "joint_states", qos)
    sent: dict[int, int] = {}
    got: dict[str, dict[int, int]] = {"odokit node": {}, "relay": {}}

    def receiver(name: str) -> Any:
        def cb(msg: Any) -> None:
            got[name][msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = time.monotonic_ns()

        return cb

    node.create_subscription(Odometry, "odom", receiver("odokit node"), qos)
    node.create_subscription(Odometry, "relay/odom", receiver("relay"), qos)
    while (
        pub.get_subscription_count() < 2
        or node.count_publishers("odom") < 1
        or node.count_publishers("relay/odom") < 1
    ):
        ex.spin_once(timeout_sec=0.05)
    spinning = True

    def spin() -> None:
        while spinning:
            ex.spin_once(timeout_sec=0.01)

    th = threading.Thread(target=spin)
    th.start()
    n = int(rate * seconds)
    msg = JointState()
    msg.name = ["left_wheel_joint", "right_wheel_joint"]
    t0 = time.monotonic_ns()
    base = 1_700_000_000 * 10**9
    for k in range(n):
        target = t0 + int(k * 1e9 / rate)
        while (now := time.monotonic_ns()) < target:
            time.sleep(max(0.0, (target - now) / 1e9 - 50e-6))
        stamp = base + k * int(1e9 / rate)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 10**9)
        msg.position = [0.01 * k, 0.0102 * k]
        sent[stamp] = time.monotonic_ns()
        pub.publish(msg)
    late = time.monotonic_ns() - t0 - int(n * 1e9 / rate)
    time.sleep(1.0)  # the last messages in flight
    spinning = False
    th.join()
    logs = {}
    for name, p in procs.items():
        p.send_signal(signal.SIGINT)
        _, logs[name] = p.communicate(timeout=120)
    rclpy.shutdown()
    res: dict[str, Any] = {"sent": n, "publisher_behind_s": late / 1e9}
    for name in procs:
        lat = np.array([got[name][s] - sent[s] for s in got[name] if s in sent]) / 1e3
        cb = _callback(logs[name], name)
        res[name] = {
            "received": len(got[name]),
            "dropped": n - len(got[name]),
            "latency_us_median": float(np.median(lat)) if lat.size else float("nan"),
            "latency_us_p99": float(np.percentile(lat, 99)) if lat.size else float("nan"),
            "callback_us_median": cb.get("callback_us_median", float("nan")),
            "callback_us_mean": cb.get("callback_us_mean", float("nan")),
            "took": int(cb.get("received", -1)),  # JointStates its callback ran for
        }
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    ap.add_argument("--relay", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--rate", type=float, default=1000.0, help="JointState messages per second")
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    if args.relay:
        return relay()
    r = drive(args.rate, args.seconds)
    node, rel = r["odokit node"], r["relay"]
    print(
        f"{r['sent']} JointState at {args.rate:g} Hz for {args.seconds:g} s "
        f"(publisher {r['publisher_behind_s'] * 1e3:.1f} ms behind schedule at the end)"
    )
    for name in ("odokit node", "relay"):
        x = r[name]
        print(
            f"  {name:11s}: took {x['took']} JointStates; the driver received {x['received']} "
            f"Odometry, dropped {x['dropped']}; callback "
            f"median {x['callback_us_median']:.1f} us (mean {x['callback_us_mean']:.1f}); "
            f"latency median {x['latency_us_median']:.0f} us, p99 {x['latency_us_p99']:.0f} us"
        )
    cb = node["callback_us_median"] / rel["callback_us_median"]
    lat = node["latency_us_median"] / rel["latency_us_median"]
    print(f"  ratio node / relay: callback median {cb:.2f}, latency median {lat:.2f}")
    return 0 if node["dropped"] == 0 and node["took"] == r["sent"] else 1


if __name__ == "__main__":
    sys.exit(main())

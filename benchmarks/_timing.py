"""Timing and the test log shared by the benchmarks."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np


def median_time(fn: Callable[[], object], repeat: int) -> float:
    """Median wall time of ``repeat`` calls, s."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def gentle_log(n: int, wheel_base: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """A robot at ~0.5 m/s sampled at 20 Hz, turning gently: 2.5 cm per sample (seeded)."""
    rng = np.random.default_rng(0)
    ds = 0.025 + 0.005 * rng.standard_normal(n)
    dth = 0.02 * rng.standard_normal(n)
    return ds - dth * wheel_base / 2, ds + dth * wheel_base / 2

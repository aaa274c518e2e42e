"""The simulator: reproducibility, memory blocking, executors, progress and bad input."""

from __future__ import annotations

import importlib.util
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from typing import Any

import numpy as np
import pytest

import odokit.core.montecarlo as mc
from odokit import OdokitInputError
from odokit.core.montecarlo import simulate
from odokit.errors import SimulationError

ENGINES = [
    "numpy",
    pytest.param(
        "numba",
        marks=pytest.mark.skipif(importlib.util.find_spec("numba") is None, reason="no numba"),
    ),
]
ARGS = ([3.0, -0.5], [1.0, 0.5], 0.4, 0.003, 0.002)
KW: dict[str, Any] = {"pose0": (1.0, 2.0, 0.3), "cov0": np.diag([1e-4, 1e-4, 1e-3])}


@pytest.mark.parametrize("engine", ENGINES)
def test_bit_identical_whatever_workers_and_chunks(engine: str) -> None:
    base = simulate(*ARGS, **KW, runs=300, partitions=50, seed=11, workers=1, engine=engine)
    for kw in [
        {"workers": 2},
        {"workers": 2, "chunk_runs": 7},
        {"workers": 1, "chunk_runs": 1},
        {"executor": ThreadPoolExecutor(3), "chunk_runs": 64},
    ]:
        other = simulate(*ARGS, **KW, runs=300, partitions=50, seed=11, engine=engine, **kw)
        assert np.array_equal(other.samples, base.samples), kw
    assert base.engine == engine


@pytest.mark.parametrize("engine", ENGINES)
def test_partition_blocking_does_not_change_the_result(
    engine: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Memory is bounded by blocks of partitions; the block size does not matter."""
    a = simulate(*ARGS, runs=20, partitions=1000, seed=3, workers=1, engine=engine)
    monkeypatch.setattr(mc, "_PART_BLOCK", 37)
    b = simulate(*ARGS, runs=20, partitions=1000, seed=3, workers=1, engine=engine)
    assert np.array_equal(a.samples, b.samples)


def test_engines_agree_to_rounding() -> None:
    pytest.importorskip("numba")
    a = simulate(*ARGS, **KW, runs=50, partitions=300, seed=2, workers=1, engine="numpy")
    b = simulate(*ARGS, **KW, runs=50, partitions=300, seed=2, workers=1, engine="numba")
    np.testing.assert_allclose(a.samples, b.samples, rtol=0, atol=1e-12)


def test_streams_are_per_run() -> None:
    """Run r is the same whatever the total number of runs."""
    a = simulate(*ARGS, runs=10, partitions=20, seed=5, workers=1)
    b = simulate(*ARGS, runs=25, partitions=20, seed=5, workers=1)
    assert np.array_equal(a.samples, b.samples[:10])
    c = simulate(*ARGS, runs=10, partitions=20, seed=6, workers=1)
    assert not np.any(a.samples == c.samples)


def test_zero_noise_is_the_exact_path() -> None:
    from odokit import dead_reckon

    r = simulate([3.0, 1.0], [1.0, 1.0], 0.4, runs=4, partitions=17, seed=0, workers=1)
    exact = dead_reckon([3.0, 1.0], [1.0, 1.0], 0.4).pose
    np.testing.assert_allclose(r.samples, np.tile(exact, (4, 1)), atol=1e-13)
    assert np.all(r.cov == 0.0)


def test_initial_pose_drawn_from_cov0() -> None:
    cov0 = np.array([[4e-4, 1e-4, 0.0], [1e-4, 2e-4, 0.0], [0.0, 0.0, 1e-3]])
    r = simulate([0.0], [0.0], 0.4, cov0=cov0, runs=20000, partitions=1, seed=9, workers=1)
    se = np.sqrt((cov0**2 + np.outer(np.diag(cov0), np.diag(cov0))) / (r.runs - 1))
    assert np.all(np.abs(r.cov - cov0) <= 4.5 * se)


def test_progress_callback() -> None:
    seen: list[tuple[int, int]] = []
    simulate(
        *ARGS,
        runs=100,
        partitions=5,
        seed=1,
        workers=1,
        chunk_runs=30,
        progress=lambda d, t: seen.append((d, t)),
    )
    assert seen == [(30, 100), (60, 100), (90, 100), (100, 100)]


class _FailingExecutor(Executor):
    """Runs tasks inline; the third one fails."""

    def __init__(self) -> None:
        self.n = 0

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Future[Any]:
        self.n += 1
        fut: Future[Any] = Future()
        if self.n == 3:
            fut.set_exception(MemoryError("worker lost"))
        else:
            fut.set_result(fn(*args, **kwargs))
        return fut


def test_executor_failure_gives_no_partial_result() -> None:
    with pytest.raises(SimulationError, match=r"simulation failed in runs 20\.\.29: MemoryError"):
        simulate(*ARGS, runs=50, partitions=5, seed=1, executor=_FailingExecutor(), chunk_runs=10)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"runs": 0}, r"`runs` to be an integer in 2\.\.\d+, got 0"),
        ({"runs": 1}, r"`runs` to be an integer in 2\.\.\d+, got 1"),
        ({"runs": 10**400}, r"`runs` to be an integer in 2\.\.\d+, got 1000000"),
        ({"runs": -5}, r"`runs` to be an integer in 2\.\."),
        ({"runs": 10.0}, "`runs` to be an integer"),
        ({"partitions": 0}, r"`partitions` to be an integer in 1\.\.1000000,"),
        ({"partitions": 10**7}, r"`partitions` to be an integer in 1\.\.1000000,"),
        ({"partitions": "10"}, "`partitions` to be an integer"),
        ({"seed": 1.5}, "`seed` to be a non-negative integer, got 1.5"),
        ({"seed": "abc"}, "`seed` to be a non-negative integer"),
        ({"seed": -1}, r"`seed` in 0\.\.2\*\*128 - 1, got -1"),
        ({"seed": True}, "`seed` to be a non-negative integer"),
        ({"workers": 0}, r"`workers` to be an integer in 1\.\."),
        ({"engine": "gpu"}, "`engine` to be one of"),
    ],
)
def test_bad_input(kw: dict[str, Any], match: str) -> None:
    args: dict[str, Any] = {"runs": 10, "partitions": 10, "seed": 1, "workers": 1} | kw
    with pytest.raises(OdokitInputError, match=match):
        simulate(*ARGS, **args)


def test_dask_local_cluster() -> None:
    """Scale-out: a dask.distributed client's executor gives the same bits."""
    distributed = pytest.importorskip("distributed")
    base = simulate(*ARGS, runs=40, partitions=20, seed=4, workers=1, chunk_runs=10)
    with distributed.Client(
        processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None
    ) as client:
        r = simulate(
            *ARGS, runs=40, partitions=20, seed=4, executor=client.get_executor(), chunk_runs=10
        )
    assert np.array_equal(r.samples, base.samples)

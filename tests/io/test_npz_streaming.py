"""The ``.npz`` trajectory is written in bounded memory (issue 21, item 13): chunks are
spooled to unnamed files and the archive assembled from them, identical in content to
``np.savez`` of the whole arrays."""

from __future__ import annotations

import os
import tracemalloc
from pathlib import Path

import numpy as np

from odokit.io.outputs import is_output_of_kind
from odokit.io.trajectories import TrajectoryWriter


def _chunk(rng: np.random.Generator, n: int, t0: float) -> tuple[np.ndarray, ...]:
    a = rng.normal(size=(n, 3, 3))
    return t0 + np.arange(n) * 0.01, rng.normal(size=(n, 3)), a @ a.transpose(0, 2, 1)


def test_chunks_give_the_arrays_np_savez_gives(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    chunks = [_chunk(rng, n, 10.0 * i) for i, n in enumerate((7, 1, 1000, 3))]
    out = tmp_path / "t.npz"
    with TrajectoryWriter(out) as w:
        for c in chunks:
            w.write(*c)
    got = np.load(out)
    assert sorted(got.files) == ["covs", "poses", "t"]
    for i, name in enumerate(("t", "poses", "covs")):
        want = np.concatenate([c[i] for c in chunks])
        assert got[name].dtype == np.float64 and np.array_equal(got[name], want), name
    assert is_output_of_kind(out, "trajectory")  # --force recognises it
    assert sorted(os.listdir(tmp_path)) == ["t.npz"]  # no spool left beside it


def test_no_chunk_gives_empty_arrays_of_the_right_shapes(tmp_path: Path) -> None:
    out = tmp_path / "e.npz"
    with TrajectoryWriter(out):
        pass
    got = np.load(out)
    assert got["t"].shape == (0,) and got["poses"].shape == (0, 3)
    assert got["covs"].shape == (0, 3, 3)


def test_memory_stays_bounded_by_the_chunk_not_the_trajectory(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    chunk = _chunk(rng, 20_000, 0.0)
    chunk_bytes = sum(a.nbytes for a in chunk)  # 2.1 MB
    chunks = 40  # 85 MB of trajectory
    tracemalloc.start()
    try:
        with TrajectoryWriter(tmp_path / "big.npz") as w:
            for _ in range(chunks):
                w.write(*chunk)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # the writer keeps a chunk's conversion and a copy block at most: far below the
    # 40 chunks an in-memory archive would hold (and np.savez copies once more)
    assert peak < 3 * chunk_bytes, (peak, chunk_bytes)
    assert np.load(tmp_path / "big.npz")["t"].shape == (chunks * 20_000,)

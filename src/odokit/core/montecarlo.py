"""Monte Carlo simulation of the continuous wheel-noise model (Chong & Kleeman section 6.1).

Model
-----
Each move ``(L, R)`` is split into ``partitions`` equal parts. Every part's two wheel
distances are perturbed by independent Gaussian errors of variance ``k**2 |d_part|``
(eq. 4) and integrated as one exact arc (:mod:`odokit.core.kinematics`); the initial pose is
drawn from ``N(pose0, cov0)``. As ``partitions`` grows this converges to the continuous
model whose first-order moments :func:`odokit.dead_reckon` gives, and whose exact moments
differ from those by the nonlinearity (Chong & Kleeman Table 7). A
:class:`~odokit.core.error_model.SlipNoise` adds, per part that moves ``ds`` and turns
``dtheta``, a distance error ``e_s`` of variance ``along**2 |ds| + turn_along**2 |dtheta|``
and a heading error ``e_th`` of variance ``turn_heading**2 |dtheta|``, applied as the wheel
errors ``e_L = e_s - B e_th / 2``, ``e_R = e_s + B e_th / 2``.

Reproducibility
---------------
Run ``r`` draws from its own stream, ``numpy.random.Generator(PCG64(SeedSequence(seed,
spawn_key=(r,))))``: first the 3 normals of its initial pose, then, move by move,
``partitions x 2`` normals (left, right), or with a nonzero SlipNoise ``partitions x 4``
(left, right, ``e_s``, ``e_th``). Every run is integrated sample by sample in a
fixed order, so the result is identical bit for bit for a given seed and engine whatever
the number of workers, the executor or the chunk size. Memory is bounded: a chunk of runs
holds at most ``_PART_BLOCK`` partitions at a time.

Outputs are world-frame end poses ``[x, y, theta]``, theta accumulated (not wrapped).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from odokit.core._noise_args import RobotNoise, noise_model
from odokit.core._special import sinc
from odokit.core.checks import (
    FloatArray,
    as_cov,
    as_pose,
    as_wheel_log,
    finite_result,
    named,
    overflow_guard,
    quoted,
)
from odokit.core.engine import check_engine
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError, SimulationError

__all__ = ["SimulationResult", "simulate"]

_PART_BLOCK = 4096  # partitions integrated per block of a chunk
_INLINE_WORK = 2_000_000  # runs x partitions below which the default is no process pool


@dataclass(frozen=True)
class SimulationResult:
    """End poses of ``runs`` simulated runs and their sample moments.

    Attributes
    ----------
    samples : ndarray, shape (runs, 3)
        End pose of every run, in run order.
    pose : ndarray, shape (3,)
        Sample mean of the end poses.
    cov : ndarray, shape (3, 3)
        Sample covariance (``ddof=1``).
    runs, partitions, seed : int
    engine : str
        The integrator used ("numpy" or "numba"); part of what makes a result reproducible.
    """

    samples: FloatArray = field(repr=False)
    pose: FloatArray
    cov: FloatArray
    runs: int
    partitions: int
    seed: int
    engine: str

    def standard_errors(self) -> dict[str, FloatArray]:
        """Sampling standard errors of the moments (Gaussian approximations).

        ``mean``: ``sigma / sqrt(M)``; ``std``: ``sigma / sqrt(2 (M - 1))``; ``cov``:
        the Wishart spread ``sqrt((S_ij^2 + S_ii S_jj) / (M - 1))``; ``corr``:
        ``(1 - rho^2) / sqrt(M - 3)``.
        """
        m = self.runs
        var = np.diag(self.cov)
        std = np.sqrt(var)
        with np.errstate(invalid="ignore", divide="ignore"):
            rho = self.cov / np.outer(std, std)
        return {
            "mean": std / math.sqrt(m),
            "std": std / math.sqrt(2.0 * (m - 1)),
            "cov": np.sqrt((self.cov**2 + np.outer(var, var)) / (m - 1)),
            "corr": (1.0 - rho**2) / math.sqrt(max(m - 3, 1)),
        }


@dataclass(frozen=True)
class _Task:
    """What one worker needs to simulate runs ``r0 .. r1 - 1`` (picklable)."""

    seed: int
    r0: int
    r1: int
    moves: FloatArray
    wheel_base: float
    k_left: float
    k_right: float
    pose0: FloatArray
    cov0_sqrt: FloatArray
    partitions: int
    engine: str
    slip: tuple[float, float, float] = (0.0, 0.0, 0.0)  # along, turn_along, turn_heading


# the largest counts accepted: beyond them the work (runs x partitions x moves) is not
# something a call should start without being told it is unbounded
MAX_RUNS = 10**9
MAX_PARTITIONS = 10**6


def _as_count(value: object, name: str, low: int = 1, high: int = 2**62) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise OdokitInputError(f"Expected `{name}` to be an integer, got {quoted(value)}")
    if not low <= value <= high:
        raise OdokitInputError(
            f"Expected `{name}` to be an integer in {low}..{high}, got {quoted(value)}"
        )
    return int(value)


def _as_seed(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise OdokitInputError(f"Expected `seed` to be a non-negative integer, got {quoted(value)}")
    if not 0 <= value < 2**128:  # what numpy's SeedSequence takes as one entropy word
        raise OdokitInputError(f"Expected `seed` in 0..2**128 - 1, got {quoted(value)}")
    return int(value)


def _sqrtm_psd(cov: FloatArray) -> FloatArray:
    """``S`` with ``S S^T = cov`` for a symmetric PSD ``cov`` (eigen-decomposition)."""
    lam, vec = np.linalg.eigh(cov)
    out: FloatArray = vec * np.sqrt(np.clip(lam, 0.0, None))
    return out


def _resolve_engine(engine: str) -> str:
    # "auto" is numba whenever installed: a simulation's work (runs x partitions) always
    # repays the compilation, unlike a short log (odokit.core.engine.use_kernel).
    have = check_engine(engine)
    if engine == "auto":
        return "numba" if have else "numpy"
    return engine


def simulate(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float | DiffDrive,
    k_left: float = 0.0,
    k_right: float = 0.0,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    *,
    noise: RobotNoise = None,
    runs: int,
    partitions: int,
    seed: int,
    workers: int | None = None,
    executor: Executor | None = None,
    chunk_runs: int | None = None,
    progress: bool | Callable[[int, int], None] = False,
    engine: str = "auto",
) -> SimulationResult:
    """Simulate ``runs`` noisy executions of a path of moves.

    Parameters
    ----------
    d_left, d_right : array_like, shape (K,)
        The moves: left and right wheel distances of each constant-curvature segment, m.
    wheel_base, k_left, k_right, pose0, cov0, noise
        As in :func:`odokit.dead_reckon` (``noise``: WheelNoise, SlipNoise or their sum;
        module docstring).
    runs : int
        Number of simulated runs M (>= 1).
    partitions : int
        Parts each move is split into (>= 1).
    seed : int
        Non-negative integer; with ``engine`` it fixes the result bit for bit.
    workers : int, optional
        Processes of the default pool (default: the machine's cores for large jobs, none
        for small ones). Ignored when ``executor`` is given.
    executor : concurrent.futures.Executor, optional
        Any executor, e.g. ``dask.distributed.Client(...).get_executor()`` for a cluster.
        It is used, not shut down.
    chunk_runs : int, optional
        Runs per task (default: enough tasks for four per worker, at most 256 runs each).
    progress : bool or callable
        ``True`` for a progress line on stderr, or ``f(done_runs, total_runs)``.
    engine : {"auto", "numpy", "numba"}
        The integrator; "auto" takes numba when it is installed.

    Returns
    -------
    SimulationResult

    Raises
    ------
    OdokitInputError
        Bad arguments.
    SimulationError
        A worker or the executor failed; no partial result is returned.

    Examples
    --------
    >>> r = simulate([3.0], [1.0], 0.4, 0.003, 0.002, runs=2000, partitions=50, seed=1)
    >>> r.samples.shape, r.pose.shape, r.cov.shape
    ((2000, 3), (3,), (3, 3))
    >>> bool(abs(r.pose[0] - (-0.38357)) < 4 * r.standard_errors()["mean"][0])
    True
    """
    dl, dr = as_wheel_log(d_left, d_right)
    b, kl, kr, slip = noise_model(wheel_base, k_left, k_right, noise)
    p0 = as_pose(pose0, "pose0")
    c0 = as_cov(cov0, "cov0")
    m = _as_count(runs, "runs", 2, MAX_RUNS)  # a sample covariance needs two runs
    n = _as_count(partitions, "partitions", 1, MAX_PARTITIONS)
    s = _as_seed(seed)
    eng = _resolve_engine(engine)
    if workers is not None:
        workers = _as_count(workers, "workers")
    if chunk_runs is not None:
        chunk_runs = _as_count(chunk_runs, "chunk_runs")

    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    use_pool = executor is None and (
        (workers is not None and workers > 1)
        or (workers is None and m * n * max(dl.size, 1) >= _INLINE_WORK and n_workers > 1)
    )
    if chunk_runs is None:
        parallel = n_workers if (use_pool or executor is not None) else 1
        chunk_runs = max(1, min(256, math.ceil(m / (4 * parallel))))
    moves = np.stack((dl, dr), axis=-1)
    sqrt0 = _sqrtm_psd(c0)
    sp = (slip.along, slip.turn_along, slip.turn_heading)
    tasks = [
        _Task(s, r0, min(r0 + chunk_runs, m), moves, b, kl, kr, p0, sqrt0, n, eng, sp)
        for r0 in range(0, m, chunk_runs)
    ]
    samples = np.empty((m, 3))
    report = _progress(progress, m)
    try:
        if executor is not None:
            _run_on(executor, tasks, samples, report)
        elif use_pool:
            with ProcessPoolExecutor(max_workers=n_workers) as pool:
                _run_on(pool, tasks, samples, report)
        else:
            for t in tasks:
                samples[t.r0 : t.r1] = _run_chunk(t)
                report(t.r1 - t.r0)
    finally:
        report(-1)
    names = named("d_left", "d_right", "wheel_base", "k_left", "k_right", "pose0", "cov0")
    with overflow_guard():  # checked here: one clear error, never inf or NaN
        finite_result(samples, "end pose", names)
        mean = samples.mean(axis=0)
        cov = np.cov(samples, rowvar=False, ddof=1)
    finite_result(cov, "sample covariance", names)
    return SimulationResult(samples, finite_result(mean, "mean", names), cov, m, n, s, eng)


def _run_on(
    executor: Executor, tasks: list[_Task], samples: FloatArray, report: Callable[[int], None]
) -> None:
    futures: dict[Future[FloatArray], _Task] = {}
    try:
        for t in tasks:
            futures[executor.submit(_run_chunk, t)] = t
        for fut in as_completed(futures):
            t = futures[fut]
            try:
                out = fut.result()
            except Exception as exc:  # any worker failure ends the whole simulation
                raise SimulationError(
                    f"simulation failed in runs {t.r0}..{t.r1 - 1}: {type(exc).__name__}: {exc}"
                ) from exc
            if out.shape != (t.r1 - t.r0, 3):
                raise SimulationError(
                    f"simulation returned shape {out.shape} for runs {t.r0}..{t.r1 - 1}"
                )
            samples[t.r0 : t.r1] = out
            report(t.r1 - t.r0)
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise


def _progress(progress: bool | Callable[[int, int], None], total: int) -> Callable[[int], None]:
    """A reporter taking runs done (or -1 at the end)."""
    if callable(progress):
        done = [0]

        def call(k: int) -> None:
            if k > 0:
                done[0] += k
                progress(done[0], total)

        return call
    if not progress:
        return lambda k: None
    # a plain line on stderr, redrawn at most once a second: the math core imports no
    # progress-bar library (the command line passes a tqdm bar as the callable form)
    import sys
    import time

    state = {"done": 0, "shown": 0.0}

    def update(k: int) -> None:
        now = time.monotonic()
        if k > 0:
            state["done"] += k
        if k < 0 or now - state["shown"] >= 1.0:
            end = "\n" if k < 0 else ""
            sys.stderr.write(f"\rsimulate: {int(state['done'])}/{total} runs{end}")
            sys.stderr.flush()
            state["shown"] = now

    return update


def _run_chunk(t: _Task) -> FloatArray:
    """End poses of runs ``t.r0 .. t.r1 - 1``, shape (r1 - r0, 3); an overflow gives
    non-finite poses, which :func:`simulate` refuses with one clear error."""
    with overflow_guard():
        return _run_chunk_unguarded(t)


def _run_chunk_unguarded(t: _Task) -> FloatArray:
    count = t.r1 - t.r0
    gens = [
        np.random.Generator(np.random.PCG64(np.random.SeedSequence(t.seed, spawn_key=(r,))))
        for r in range(t.r0, t.r1)
    ]
    z0 = np.array([g.standard_normal(3) for g in gens]).reshape(count, 3)
    state = t.pose0 + z0 @ t.cov0_sqrt.T
    dl, dr = t.moves[:, 0] / t.partitions, t.moves[:, 1] / t.partitions
    sl, sr = t.k_left * np.sqrt(np.abs(dl)), t.k_right * np.sqrt(np.abs(dr))  # eq. 4
    slip = _slip_stds(t, dl, dr) if any(t.slip) else None
    if t.engine == "numba":  # normals drawn inside the compiled loop, same streams
        from odokit.core._mc_kernels import integrate_runs

        integrate_runs(gens, state, dl, dr, sl, sr, t.partitions, t.wheel_base, slip)
        return state
    width = 2 if slip is None else 4
    buf = np.empty((count, min(t.partitions, _PART_BLOCK), width))
    for k in range(dl.shape[0]):
        done = 0
        while done < t.partitions:
            nb = min(_PART_BLOCK, t.partitions - done)
            z = buf[:, :nb]
            for i, g in enumerate(gens):
                g.standard_normal(out=z[i])
            std = (sl[k], sr[k]) if slip is None else (sl[k], sr[k], slip[0][k], slip[1][k])
            _integrate_block_numpy(state, z, dl[k], dr[k], std, t.wheel_base)
            done += nb
    return state


def _slip_stds(t: _Task, dl: FloatArray, dr: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Standard deviations of a part's slip errors ``e_s``, ``e_th`` per move (SlipNoise)."""
    along, turn_along, turn_heading = t.slip
    ads, adt = np.abs(0.5 * (dl + dr)), np.abs((dr - dl) / t.wheel_base)
    return np.sqrt(along**2 * ads + turn_along**2 * adt), turn_heading * np.sqrt(adt)


def _integrate_block_numpy(
    state: FloatArray, z: FloatArray, dl: float, dr: float, std: tuple[float, ...], b: float
) -> None:
    """Advance ``state`` (runs, 3) through the partitions of ``z`` (runs, nb, 2 or 4), in
    place; ``std``: the standard deviations of the left and right wheel errors and, with
    slip, of ``e_s`` and ``e_th`` (module docstring).

    Running sums start from the state and add in partition order, as a sample-by-sample
    composition does, so the result does not depend on how partitions are blocked.
    """
    left = dl + std[0] * z[:, :, 0]
    right = dr + std[1] * z[:, :, 1]
    if len(std) == 4:  # SlipNoise: e_L = e_s - B e_th / 2, e_R = e_s + B e_th / 2
        e_s, half = std[2] * z[:, :, 2], (0.5 * b * std[3]) * z[:, :, 3]
        left += e_s - half
        right += e_s + half
    ds = 0.5 * (left + right)
    a = (right - left) / b
    cnt, nb = a.shape
    theta = np.empty((cnt, nb + 1))
    theta[:, 0] = state[:, 2]
    theta[:, 1:] = a
    np.cumsum(theta, axis=1, out=theta)
    phi = theta[:, :-1] + 0.5 * a
    chord = ds * sinc(0.5 * a)
    acc = np.empty((cnt, nb + 1))
    for col, trig in ((0, np.cos), (1, np.sin)):
        acc[:, 0] = state[:, col]
        np.multiply(chord, trig(phi), out=acc[:, 1:])
        np.cumsum(acc, axis=1, out=acc)
        state[:, col] = acc[:, -1]
    state[:, 2] = theta[:, -1]

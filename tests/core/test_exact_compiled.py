"""The compiled exact moments (engine="numba") against the numpy path, and the engine choice.

The comparisons need numba and are skipped without it; the engine choice and the numpy
path's independence of numba are tested either way (numba hidden by a monkeypatch).
"""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from test_psd import assert_psd, cov0, moves, noise, start

from odokit import OdokitInputError
from odokit.core import engine as engine_module
from odokit.core import exact
from odokit.core.exact import exact_moments
from references import relerr

HAVE_NUMBA = importlib.util.find_spec("numba") is not None
needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")
B = 0.4
RTOL = 1e-12


def both(*args: object, **kw: object) -> tuple[exact.ExactMoments, exact.ExactMoments]:
    return (
        exact_moments(*args, engine="numpy", **kw),  # type: ignore[arg-type]
        exact_moments(*args, engine="numba", **kw),  # type: ignore[arg-type]
    )


def assert_agree(
    ref: exact.ExactMoments, got: exact.ExactMoments, pose0: object = (0.0, 0.0, 0.0)
) -> None:
    """Covariance to 1e-12 relative; the mean to 1e-12 of the displacement or the spread,
    whichever is larger (the error estimate's scale: a move far smaller than its own noise
    has no other); the error estimate (a relative difference of two results, so it keeps
    fewer digits) to 1e-6 relative or 1e-12."""
    assert np.array_equal(got.cov, got.cov.T)
    assert relerr(got.cov, ref.cov) <= RTOL or not np.any(ref.cov)
    p0 = np.asarray(pose0, dtype=float)
    span = max(float(np.abs(ref.pose - p0).max()), float(np.sqrt(np.diag(ref.cov).max())))
    assert float(np.abs(got.pose - ref.pose).max()) <= RTOL * span
    assert abs(got.error - ref.error) <= 1e-6 * ref.error + RTOL


def random_path(rng: np.random.Generator, n: int, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Random moves: any, straight lines, spot turns, or all three interleaved."""
    dl = rng.uniform(-3.0, 6.0, n)
    dr = {"line": dl.copy(), "spot": -dl}.get(kind, rng.uniform(-3.0, 6.0, n))
    if kind == "mixed":
        dr[::3], dr[1::3] = dl[::3], -dl[1::3]
    return dl, dr


@needs_numba
@pytest.mark.parametrize("kind", ["any", "line", "spot", "mixed"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_paths_agree(kind: str, seed: int) -> None:
    rng = np.random.default_rng(seed)
    dl, dr = random_path(rng, int(rng.integers(1, 12)), kind)
    a = rng.normal(size=(3, 3)) * [0.05, 0.05, 0.1]
    kl, kr = rng.uniform(1e-4, 0.1, 2)
    pose0 = (rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(-7.0, 7.0))
    assert_agree(*both(dl, dr, B, kl, kr, pose0=pose0, cov0=a @ a.T), pose0)


@needs_numba
@pytest.mark.parametrize("start_pose", [(5e5, 4e6, 0.3), (1e6, -1e6, 2.0), (-1e7, 3e6, -2.0)])
def test_far_from_the_origin(start_pose: tuple[float, float, float]) -> None:
    """Relative coordinates in the compiled loop too: the covariance far away is the one at
    the origin bit for bit, and agrees with the numpy path's."""
    dl, dr = np.array([3.0, 1.0, -0.5, 2.0]), np.array([1.0, 1.5, 0.4, -2.0])
    c0 = np.diag([1e-4, 2e-4, 1e-3])
    here = exact_moments(
        dl, dr, B, 3e-3, 2e-3, pose0=(0.0, 0.0, start_pose[2]), cov0=c0, engine="numba"
    )
    ref, far = both(dl, dr, B, 3e-3, 2e-3, pose0=start_pose, cov0=c0)
    assert np.array_equal(far.cov, here.cov)
    assert_agree(ref, far, start_pose)
    shift = far.pose - here.pose
    tol = 4 * np.spacing(max(map(abs, start_pose)))
    assert np.allclose(shift[:2], start_pose[:2], rtol=0, atol=tol)


@needs_numba
def test_long_path_agrees() -> None:
    rng = np.random.default_rng(7)
    dl = rng.uniform(0.5, 3.0, 1000)
    dr = dl + rng.normal(0.0, 0.3, 1000)
    dr[::50] = -dl[::50]  # spot turns
    dr[1::50] = dl[1::50]  # straight lines
    assert_agree(*both(dl, dr, B, 0.01, 0.02, pose0=(3e5, -2e6, 1.0)), (3e5, -2e6, 1.0))


@needs_numba
@pytest.mark.parametrize("levels", [2, 3, 5, 12, 18, 24])
def test_levels_and_large_partition_turns(levels: int) -> None:
    """Few levels give partitions turning by more than 1 rad (the closed-form chord
    deviation) and nodes near a zero turn (|t| < 1/2)."""
    dl, dr = np.array([-4.0, 3.0, 0.2, 1.0]), np.array([4.0, -2.5, 0.3, 1.0])
    assert_agree(*both(dl, dr, B, 0.05, 0.03, levels=levels))


@needs_numba
@pytest.mark.parametrize("k", [(0.0, 0.05), (0.05, 0.0), (1e-9, 1e-9), (0.2, 0.2)])
def test_one_wheel_noiseless_and_extreme_noise(k: tuple[float, float]) -> None:
    """A rank-one partition covariance (one wheel noiseless), tiny and large noise."""
    dl, dr = np.array([15.0, 2.0, -1.0]), np.array([10.0, 2.0, 1.0])
    assert_agree(*both(dl, dr, B, *k, pose0=(1.0, 2.0, 0.5)), (1.0, 2.0, 0.5))


@needs_numba
def test_table7_and_cli_value() -> None:
    ref, got = both([15.0], [10.0], B, 0.1, 0.1)
    assert_agree(ref, got)
    assert round(float(np.sqrt(got.cov[0, 0])), 4) == 1.0999


@needs_numba
def test_noise_free_is_exactly_zero() -> None:
    ex = exact_moments([3.0, 1.0], [1.0, 2.0], B, 0.0, 0.0, pose0=(1e6, -1e6, 0.0), engine="numba")
    assert not np.any(ex.cov) and ex.error == 0.0


@needs_numba
def test_gaussian_start_only() -> None:
    """No wheel noise: every moment comes from the start covariance (Stein's lemma)."""
    c0 = np.diag([1e-8, 3e-8, 0.09])
    assert_agree(*both([2.0], [2.0], B, pose0=(5e5, 4e6, 0.7), cov0=c0), (5e5, 4e6, 0.7))


@needs_numba
@pytest.mark.parametrize(
    ("args", "match"),
    [
        (([1e308, 1e308], [1e308, 1e308], B), "finite mean pose"),
        (([3.0], [1.0], B, 1e300, 0.0), "heading standard deviation"),
        (([3.0], [1.0], 1e-300, 1e-3, 0.0), "heading standard deviation"),
    ],
)
def test_overflow_is_refused_by_both_engines(args: tuple[object, ...], match: str) -> None:
    for engine in ("numpy", "numba"):
        with pytest.raises(OdokitInputError, match=match):
            exact_moments(*args, engine=engine)  # type: ignore[arg-type]


@needs_numba
@settings(max_examples=60)
@given(moves(), noise, start, cov0())
def test_psd_and_agreement_on_singular_paths(m, k, p0, c0) -> None:  # type: ignore[no-untyped-def]
    """test_psd's paths (straight lines, spot turns, zero motion, rank-deficient starts, 1e6 m
    from the origin): PSD, and equal to the numpy path."""
    ref, got = both(*m, B, *k, pose0=p0, cov0=c0)
    assert_psd(got.cov)
    assert got.error < 1e-4
    assert_agree(ref, got, p0)


# ---------------------------------------------------------------- the engine choice
def test_bad_engine_is_refused() -> None:
    with pytest.raises(OdokitInputError, match="`engine`"):
        exact_moments([1.0], [1.0], B, 0.01, 0.01, engine="fortran")


def _hide_numba(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "numba" else real(name, *a)
    )
    monkeypatch.setattr(engine_module, "have_numba", lambda: False)  # its lookup is cached


def test_without_numba_the_numpy_path_runs_unchanged(monkeypatch: pytest.MonkeyPatch) -> None:
    dl, dr = np.array([3.0, 1.0]), np.array([1.0, 2.0])
    ref = exact_moments(dl, dr, B, 0.01, 0.02, engine="numpy")
    _hide_numba(monkeypatch)
    monkeypatch.setattr(exact, "_COMPILED_ALWAYS", 1)  # auto would take numba for any path
    monkeypatch.setitem(sys.modules, exact._KERNEL_MODULE, sys.modules.get(exact._KERNEL_MODULE))
    got = exact_moments(dl, dr, B, 0.01, 0.02)
    assert np.array_equal(got.cov, ref.cov) and np.array_equal(got.pose, ref.pose)
    assert got.error == ref.error
    with pytest.raises(OdokitInputError, match="needs numba"):
        exact_moments(dl, dr, B, 0.01, 0.02, engine="numba")


def test_auto_choice(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delitem(sys.modules, exact._KERNEL_MODULE, raising=False)
    monkeypatch.delitem(sys.modules, "numba", raising=False)
    assert not exact._use_compiled("numpy", 10**6)
    assert not exact._use_compiled("auto", exact._COMPILED_WARM)
    assert exact._use_compiled("auto", exact._COMPILED_ALWAYS) == HAVE_NUMBA
    monkeypatch.setitem(sys.modules, "numba", sys.modules.get("odokit"))  # "numba imported"
    assert exact._use_compiled("auto", exact._COMPILED_WARM) == HAVE_NUMBA
    assert not exact._use_compiled("auto", exact._COMPILED_WARM - 1)
    monkeypatch.setitem(sys.modules, exact._KERNEL_MODULE, sys.modules.get("odokit"))
    assert exact._use_compiled("auto", 1) == HAVE_NUMBA
    _hide_numba(monkeypatch)
    assert not exact._use_compiled("auto", 10**6)


@needs_numba
def test_auto_takes_the_compiled_path_once_loaded() -> None:
    import odokit.core._exact_kernels  # noqa: F401

    dl, dr = np.array([3.0, 1.0]), np.array([1.0, 2.0])
    auto = exact_moments(dl, dr, B, 0.01, 0.02)
    compiled = exact_moments(dl, dr, B, 0.01, 0.02, engine="numba")
    assert np.array_equal(auto.cov, compiled.cov) and auto.error == compiled.error

"""``research/between_sets/noise_spread.py``: the share inside the 95 % region when the noise
variances spread between sets (the reason the noise terms get no between-set term,
docs/calibration.md), its quadrature against a seeded Monte Carlo, and its output file."""

from __future__ import annotations

import contextlib
import importlib.util
import io
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from odokit.core.stats import CHI2_3DOF_95

ROOT = Path(__file__).resolve().parents[2]


def _script():  # type: ignore[no-untyped-def]
    path = ROOT / "research" / "between_sets" / "noise_spread.py"
    spec = importlib.util.spec_from_file_location("noise_spread", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("cv", [0.3, 1.0])
def test_the_quadrature_agrees_with_a_monte_carlo(cv: float) -> None:
    """400,000 sets' scale s (lognormal, mean 1) times a chi-square(3) draw: the share inside
    within 4 binomial standard errors (about 1.6e-3) of the quadrature, the mean NEES 3
    within 4 of its standard errors."""
    rng = np.random.default_rng(20261222)
    n = 400_000
    sigma = np.sqrt(np.log1p(cv * cv))
    s = np.exp(rng.normal(-0.5 * sigma * sigma, sigma, n))
    nees = s * stats.chi2.rvs(3, size=n, random_state=rng)
    share = float(np.mean(nees <= CHI2_3DOF_95))
    want = _script().share_inside(cv)
    assert abs(share - want) <= 4 * np.sqrt(want * (1 - want) / n)
    assert abs(nees.mean() - 3.0) <= 4 * nees.std() / np.sqrt(n)
    assert want < 0.95  # a spread puts fewer inside, never more


def test_the_output_file_is_what_the_script_prints() -> None:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        _script().main()
    text = (ROOT / "docs" / "research" / "between_sets" / "noise_spread.txt").read_text()
    assert buf.getvalue() == text

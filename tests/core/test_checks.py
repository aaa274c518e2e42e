"""Bad input: an OdokitInputError (a ValueError) that names the argument and the expectation."""

from __future__ import annotations

import numpy as np
import pytest

from odokit import OdokitInputError, arc_covariance, dead_reckon, propagate_arc


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"d_left": [1.0, np.nan]}, r"Expected `d_left` to be finite, got nan at flat index 1"),
        ({"d_right": [np.inf, 1.0]}, r"Expected `d_right` to be finite"),
        ({"d_left": [1.0, 2.0, 3.0]}, r"same length, got 3 and 2"),
        ({"d_left": [[1.0, 2.0]]}, r"`d_left` to have 1 dimension"),
        ({"d_left": ["a", "b"]}, r"`d_left` to be numeric"),
        ({"wheel_base": 0.0}, r"`wheel_base` to be > 0, got 0.0"),
        ({"wheel_base": -0.4}, r"`wheel_base` to be > 0"),
        ({"wheel_base": np.nan}, r"`wheel_base` to be finite"),
        ({"k_left": -0.01}, r"`k_left` to be >= 0, got -0.01"),
        ({"k_right": np.nan}, r"`k_right` to be finite"),
        ({"pose0": (0.0, 0.0)}, r"`pose0` to have shape \(3,\)"),
        ({"cov0": np.eye(2)}, r"`cov0` to have shape \(3, 3\)"),
        ({"cov0": [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]}, r"`cov0` to be symmetric"),
        ({"cov0": np.diag([1.0, -1e-3, 1.0])}, r"`cov0` to be positive semi-definite"),
        ({"cov0": [[1, 2, 0], [2, 1, 0], [0, 0, 1]]}, r"`cov0` to be positive semi-definite"),
        ({"cov0": [[0, 1e-3, 0], [1e-3, 1, 0], [0, 0, 1]]}, r"positive semi-definite"),
        ({"cov0": np.full((3, 3), np.nan)}, r"`cov0` to be finite"),
    ],
)
def test_dead_reckon_rejects(kwargs: dict[str, object], match: str) -> None:
    args: dict[str, object] = {
        "d_left": [1.0, 2.0],
        "d_right": [1.0, 2.5],
        "wheel_base": 0.4,
        "k_left": 0.01,
        "k_right": 0.01,
    } | kwargs
    with pytest.raises(OdokitInputError, match=match):
        dead_reckon(**args)  # type: ignore[arg-type]


def test_errors_are_value_errors() -> None:
    assert issubclass(OdokitInputError, ValueError)


def test_psd_cov0_with_zero_rows_accepted() -> None:
    cov0 = np.diag([0.0, 1e-4, 0.0])
    r = dead_reckon([1.0], [1.0], 0.4, cov0=cov0)
    assert r.covs[0][1, 1] == 1e-4


def test_arc_covariance_rejects_unbroadcastable() -> None:
    with pytest.raises(OdokitInputError, match="broadcast together"):
        arc_covariance([1.0, 2.0], [1.0, 2.0, 3.0], 0.4)


def test_propagate_rejects_bad_cov() -> None:
    with pytest.raises(OdokitInputError, match="`cov` to have shape"):
        propagate_arc([0, 0, 0], np.eye(4), 1.0, 1.0, 0.4)


def test_input_not_modified() -> None:
    dl = np.array([1.0, 2.0])
    cov0 = np.diag([1e-4, 1e-4, 1e-4])
    before = (dl.copy(), cov0.copy())
    dead_reckon(dl, dl, 0.4, 0.01, 0.01, cov0=cov0)
    assert np.array_equal(dl, before[0]) and np.array_equal(cov0, before[1])


def test_the_chi_square_constants_are_the_quantiles_to_the_bit() -> None:
    """core.stats writes its 95 % chi-square constants as numbers (so that a command that
    only scores a covariance does not import scipy): they are chi2_quantile's, and
    scipy.stats.chi2.ppf's to the last bit or two."""
    from scipy.stats import chi2

    from odokit.core.stats import CHI2_1DOF_95, CHI2_2DOF_95, CHI2_3DOF_95, chi2_quantile

    for dof, value in enumerate((CHI2_1DOF_95, CHI2_2DOF_95, CHI2_3DOF_95), start=1):
        assert value == chi2_quantile(0.95, dof)
        assert value == pytest.approx(float(chi2.ppf(0.95, dof)), rel=4e-16)

"""Every float argument of the public API at the extremes: a finite result or one
``OdokitInputError`` with a short message, never a traceback, a warning, inf or NaN.

The values are the classes the second audit found (issue 21, items 7 and 21): integers and
Decimals beyond float64 (``10**400``), the largest and smallest floats, float32's largest,
NaN, booleans, strings and None. Warnings are errors here, as in the whole suite.
"""

from __future__ import annotations

import decimal
from typing import Any

import numpy as np
import pytest

import odokit
from odokit.errors import OdokitInputError

B = 0.4
ZERO_COV = np.zeros((3, 3))
# each public function with arguments that work; one argument at a time is replaced
CALLS: dict[str, dict[str, Any]] = {
    "arc_covariance": dict(d_left=1.0, d_right=1.2, wheel_base=B, k_left=1e-3, k_right=1e-3),
    "straight_line_covariance": dict(distance=1.0, wheel_base=B, k_left=1e-3, k_right=1e-3),
    "spot_turn_covariance": dict(dtheta=1.0, wheel_base=B, k_left=1e-3, k_right=1e-3),
    "propagate_arc": dict(
        pose=[0.0, 0.0, 0.0],
        cov=ZERO_COV,
        d_left=0.1,
        d_right=0.12,
        wheel_base=B,
        k_left=1e-3,
        k_right=1e-3,
    ),
    "classical_step": dict(
        pose=[0.0, 0.0, 0.0],
        cov=ZERO_COV,
        distance=0.1,
        rotation=0.01,
        var_distance=1e-4,
        var_rotation=1e-5,
    ),
    "dead_reckon": dict(
        d_left=[0.1, 0.2], d_right=[0.1, 0.25], wheel_base=B, k_left=1e-3, k_right=1e-3
    ),
    "classical_predict": dict(
        d_left=[0.1, 0.2], d_right=[0.1, 0.25], wheel_base=B, k_left=1e-3, k_right=1e-3
    ),
    "exact_moments": dict(d_left=[1.0], d_right=[1.2], wheel_base=B, k_left=1e-3, k_right=1e-3),
    "simulate": dict(
        d_left=[1.0],
        d_right=[1.2],
        wheel_base=B,
        k_left=1e-3,
        k_right=1e-3,
        runs=20,
        partitions=2,
        seed=1,
    ),
    "integrate": dict(d_left=[0.1, 0.2], d_right=[0.1, 0.25], wheel_base=B),
    "arc_step": dict(pose=[0.0, 0.0, 0.0], d_left=0.1, d_right=0.12, wheel_base=B),
    "arc_jacobians": dict(pose=[0.0, 0.0, 0.0], d_left=0.1, d_right=0.12, wheel_base=B),
}
EXTREMES: list[Any] = [
    10**400,
    -(10**400),
    decimal.Decimal("1e400"),
    decimal.Decimal("1.5"),
    1e308,
    -1e308,
    1e200,
    1e-300,
    5e-324,
    -5e-324,
    np.float32(3e38),
    float("nan"),
    True,
    "1",
    None,
    0.0,
    -1.0,
]


def _replace(value: Any, new: Any) -> Any:
    """``value`` with ``new`` in its first entry (a scalar becomes ``new``)."""
    if isinstance(value, list | np.ndarray) and np.ndim(value) > 0:
        out = np.array(value, dtype=object)
        out.flat[0] = new
        return out.tolist()
    return new


def _arrays(result: Any) -> list[np.ndarray]:
    if isinstance(result, np.ndarray):
        return [result]
    out = []
    for part in result if isinstance(result, tuple) else ():
        out += _arrays(part)
    for attr in ("pose", "cov", "poses", "covs"):
        if hasattr(result, attr):
            out.append(np.asarray(getattr(result, attr)))
    return out


CASES = [
    pytest.param(name, arg, value, id=f"{name}-{arg}-{value!r:.20}")
    for name, kwargs in CALLS.items()
    for arg in kwargs
    for value in EXTREMES
]


@pytest.mark.parametrize(("name", "arg", "value"), CASES)
def test_extreme_argument_gives_a_finite_result_or_one_clear_error(
    name: str, arg: str, value: Any
) -> None:
    kwargs = dict(CALLS[name])
    kwargs[arg] = _replace(kwargs[arg], value)
    try:
        result = getattr(odokit, name)(**kwargs)
    except OdokitInputError as exc:
        message = str(exc)
        assert "\n" not in message and len(message) <= 400, message
        return
    for a in _arrays(result):
        assert np.all(np.isfinite(np.asarray(a, dtype=float))), (name, arg, value)


def test_the_base_calls_work() -> None:
    """Each row of CALLS succeeds as written (else the cases above test nothing)."""
    for name, kwargs in CALLS.items():
        out = _arrays(getattr(odokit, name)(**kwargs))
        assert out and all(np.all(np.isfinite(a)) for a in out), name

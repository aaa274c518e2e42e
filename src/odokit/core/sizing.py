"""Sensor sizing: how good do the sensors need to be? (Kelly 2002, section 1.1)

The input response of eq. 9 is linear in the error model's variances, so scaling every
variance of a noise budget by ``f`` gives ``P(f) = P_init + f P_input``. For a required
bound on the final error this finds the ``f`` that meets it exactly:

* ``max_std_x`` / ``max_std_y`` / ``max_std_theta``: ``P_ii(f) = bound^2``, solved in closed
  form;
* ``max_ellipse_95``: the semi-major axis of the 95 % position ellipse,
  ``sqrt(chi2_2(0.95) lambda_max(P_xy(f)))`` with ``chi2_2(0.95) = -2 ln 0.05 = 5.991``
  (the 2-dof chi-square quantile; GTSAM's 2.4477 is its square root), increasing in ``f``;
  solved as the root of the 2 x 2 characteristic polynomial (a quadratic in ``f``).

The budget's relative sizes are kept: every ``k`` scales by ``sqrt(f)``, every variance
density (encoder ``alpha``, gyro, compass) by ``f``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from odokit.core.checks import FloatArray, as_positive_scalar, finite_result, named, overflow_guard
from odokit.core.kelly import ErrorModel, ErrorSource, Trajectory, propagate
from odokit.core.stats import CHI2_2DOF_95
from odokit.errors import OdokitInputError

__all__ = ["SizingResult", "ellipse_95_semi_major", "required_scale"]


@dataclass(frozen=True)
class SizingResult:
    """``variance_scale`` (f), the scaled model and the final covariance it gives."""

    variance_scale: float
    model: ErrorModel
    cov: FloatArray

    def parameters(self) -> dict[str, float]:
        return self.model.parameters()


def ellipse_95_semi_major(cov: ArrayLike) -> float:
    """Semi-major axis of the 95 % confidence ellipse of a position covariance, m."""
    c = np.asarray(cov, dtype=float)[:2, :2]
    return math.sqrt(CHI2_2DOF_95 * max(float(np.linalg.eigvalsh(c)[-1]), 0.0))


def required_scale(
    traj: Trajectory,
    budget: ErrorSource | ErrorModel,
    *,
    cov0: ArrayLike | None = None,
    max_std_x: float | None = None,
    max_std_y: float | None = None,
    max_std_theta: float | None = None,
    max_ellipse_95: float | None = None,
) -> SizingResult:
    """The factor ``f`` on the budget's variances that meets one bound exactly at the end.

    Raises
    ------
    OdokitInputError
        No bound or more than one; a bound the initial covariance alone already exceeds; a
        budget that does not affect the bounded quantity.
    """
    model = budget if isinstance(budget, ErrorModel) else ErrorModel((budget,))
    bounds = {
        k: v
        for k, v in {
            "max_std_x": max_std_x,
            "max_std_y": max_std_y,
            "max_std_theta": max_std_theta,
            "max_ellipse_95": max_ellipse_95,
        }.items()
        if v is not None
    }
    if len(bounds) != 1:
        raise OdokitInputError(
            "Expected exactly one of max_std_x, max_std_y, max_std_theta, max_ellipse_95, "
            f"got {sorted(bounds) or 'none'}"
        )
    ((name, value),) = bounds.items()
    bound = as_positive_scalar(value, name)
    p_init = propagate(traj, ErrorModel(), cov0).cov
    p_in = propagate(traj, model, None).cov
    # bound * bound, not bound**2 (a Python float power raises OverflowError); the scale
    # f = (bound^2 - initial) / input overflows for a budget that barely matters
    with overflow_guard():
        target = float(finite_result(bound * bound, "squared bound", named(name)))
        names = named(name, *model.parameters(), "cov0", "d_left", "d_right", "wheel_base")
        if name == "max_ellipse_95":
            f = _ellipse_scale(p_init[:2, :2], p_in[:2, :2], target / CHI2_2DOF_95, name)
        else:
            i = {"max_std_x": 0, "max_std_y": 1, "max_std_theta": 2}[name]
            f = _linear_scale(p_init[i, i], p_in[i, i], target, name)
        f = float(finite_result(f, "variance scale", names, _GROWTH))
        cov = finite_result(p_init + f * p_in, "covariance", names, _GROWTH)
    return SizingResult(f, model.scaled(f), cov)


_GROWTH = " (the scale is the bound squared over the variance the budget gives)"


def _linear_scale(a: float, b: float, target: float, name: str) -> float:
    if a >= target:
        raise OdokitInputError(
            f"`{name}` cannot be met: the initial covariance alone gives {math.sqrt(a):.6g}"
        )
    if b <= 0.0:
        raise OdokitInputError(f"`{name}`: the noise budget does not affect this quantity")
    return (target - a) / b


def _ellipse_scale(a: FloatArray, b: FloatArray, target: float, name: str) -> float:
    """Smallest-root ``f`` with ``lambda_max(a + f b) = target`` (increasing in ``f``)."""
    if float(np.linalg.eigvalsh(a)[-1]) >= target:
        raise OdokitInputError(f"`{name}` cannot be met: the initial covariance alone exceeds it")
    nb = float(np.linalg.eigvalsh(b)[-1])
    if nb <= 0.0:
        raise OdokitInputError(f"`{name}`: the noise budget does not affect the position")
    # f = g target / nb with det(a / target + g b / nb - I) = 0: c2 g^2 + c1 g + c0 = 0, all
    # of order one whatever the units (f itself may overflow: the caller refuses it)
    unit = target / nb
    a, b, target = a / target, b / nb, 1.0
    al, bl = a - np.eye(2), b
    c2 = bl[0, 0] * bl[1, 1] - bl[0, 1] ** 2
    c1 = al[0, 0] * bl[1, 1] + bl[0, 0] * al[1, 1] - 2 * al[0, 1] * bl[0, 1]
    c0 = al[0, 0] * al[1, 1] - al[0, 1] ** 2
    roots = np.roots([c2, c1, c0]) if c2 != 0.0 else np.array([-c0 / c1])
    good = [
        float(r.real)
        for r in np.atleast_1d(roots)
        if np.isfinite(r)
        and abs(r.imag) < 1e-12 * max(1.0, abs(r.real))
        and r.real > 0
        and abs(float(np.linalg.eigvalsh(a + r.real * b)[-1]) - target) <= 1e-9 * target
    ]
    if not good:  # pragma: no cover - the polynomial always has the root for PSD inputs
        raise OdokitInputError(f"`{name}`: no scale meets the bound")
    return min(good) * unit

"""Chi-square quantiles and the normalized estimation error squared (NEES).

A pose error ``e`` (shape (..., 3), ``[x, y, theta]``) under a Gaussian of covariance ``P``
has NEES ``e^T P^-1 e``, chi-square with 3 degrees of freedom when the covariance is
honest: mean 3, and 95 % of the values at most :data:`CHI2_3DOF_95`. Heading errors are
wrapped to (-pi, pi] before scoring.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import gammaincinv

from odokit.core.checks import FloatArray

__all__ = [
    "CHI2_1DOF_95",
    "CHI2_2DOF_95",
    "CHI2_3DOF_95",
    "chi2_quantile",
    "nees",
    "wrap_angle",
]


def chi2_quantile(p: float, dof: int) -> float:
    """The ``p`` quantile of the chi-square distribution with ``dof`` degrees of freedom.

    ``2 P^-1(dof / 2, p)`` with ``P`` the regularized lower incomplete gamma function: the
    same number as ``scipy.stats.chi2.ppf(p, dof)`` (to the bit for 1-3 dof at 95 %), without
    importing scipy.stats (0.8 s) into every command that scores a covariance.
    """
    return float(2.0 * gammaincinv(0.5 * dof, p))


CHI2_1DOF_95 = chi2_quantile(0.95, 1)  # 3.8415
CHI2_2DOF_95 = chi2_quantile(0.95, 2)  # 5.9915 = -2 ln 0.05; GTSAM's 2.4477 is its root
CHI2_3DOF_95 = chi2_quantile(0.95, 3)  # 7.8147


def wrap_angle(a: ArrayLike) -> FloatArray:
    """Angles wrapped to (-pi, pi]."""
    x = np.asarray(a, dtype=float)
    out: FloatArray = -np.remainder(-x + np.pi, 2.0 * np.pi) + np.pi
    return out


def nees(errors: ArrayLike, covs: ArrayLike) -> FloatArray:
    """``e^T P^-1 e`` for pose errors (..., 3) and covariances (..., 3, 3); heading wrapped.

    Examples
    --------
    >>> float(nees([0.1, 0.0, 2 * np.pi], np.diag([0.01, 1.0, 1.0])))
    1.0
    """
    e = np.array(errors, dtype=float)
    e[..., 2] = wrap_angle(e[..., 2])
    p = np.asarray(covs, dtype=float)
    out: FloatArray = np.einsum("...i,...i->...", e, np.linalg.solve(p, e[..., None])[..., 0])
    return out

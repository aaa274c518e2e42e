"""Chi-square quantiles and the normalized estimation error squared (NEES).

A pose error ``e`` (shape (..., 3), ``[x, y, theta]``) under a Gaussian of covariance ``P``
has NEES ``e^T P^-1 e``, chi-square with 3 degrees of freedom when the covariance is
honest: mean 3, and 95 % of the values at most :data:`CHI2_3DOF_95`. Heading errors are
wrapped to (-pi, pi] before scoring: :func:`wrap_angle`, the one angle wrapping of odokit.

A ground truth compared with odometry has its own error: :func:`ground_truth_cov` is its
covariance (world frame), added to the odometry's wherever the two are compared.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from odokit.core.checks import FloatArray
from odokit.errors import OdokitInputError

__all__ = [
    "CHI2_1DOF_95",
    "CHI2_2DOF_95",
    "CHI2_3DOF_95",
    "GROUND_TRUTH_SIGMA",
    "chi2_quantile",
    "correlation",
    "ground_truth_cov",
    "nees",
    "nees_summary",
    "standard_deviations",
    "wrap_angle",
]


def chi2_quantile(p: float, dof: int) -> float:
    """The ``p`` quantile of the chi-square distribution with ``dof`` degrees of freedom.

    ``2 P^-1(dof / 2, p)`` with ``P`` the regularized lower incomplete gamma function: the
    same number as ``scipy.stats.chi2.ppf(p, dof)`` (to the bit for 1-3 dof at 95 %), without
    importing scipy.stats (0.8 s) into every command that scores a covariance; scipy.special
    itself is imported on the first call (0.18 s, which the constants below spare every
    command: they are its values, tests/core/test_checks.py holds them to the bit).
    """
    from scipy.special import gammaincinv

    return float(2.0 * gammaincinv(0.5 * dof, p))


CHI2_1DOF_95 = 3.841458820694124  # chi2_quantile(0.95, 1)
CHI2_2DOF_95 = 5.991464547107979  # (.., 2) = -2 ln 0.05; GTSAM's 2.4477 is its root
CHI2_3DOF_95 = 7.814727903251179  # (.., 3)


def wrap_angle(a: ArrayLike) -> FloatArray:
    """Angles wrapped to (-pi, pi]."""
    x = np.asarray(a, dtype=float)
    out: FloatArray = -np.remainder(-x + np.pi, 2.0 * np.pi) + np.pi
    return out


# Standard deviations of a motion-capture ground truth's own pose error, x, y (m) and theta
# (rad): the default wherever a ground truth is compared with odometry.
GROUND_TRUTH_SIGMA = (1e-3, 1e-3, 2e-3)


def ground_truth_cov(
    gt_sigma: ArrayLike = GROUND_TRUTH_SIGMA,
    pose: ArrayLike | None = None,
    origin: ArrayLike | None = None,
) -> FloatArray:
    """The covariance of a ground truth's own pose error, shape (3, 3) (or (..., 3, 3)).

    White ground-truth noise of standard deviations ``gt_sigma = (sx, sy, stheta)`` has
    covariance ``N = diag(sx^2, sy^2, stheta^2)`` at each pose. A ground truth taken
    relative to its pose at ``origin`` (its first sample, say) carries that sample's noise
    too: at ``pose`` (shape (..., 3)) the covariance is ``N + Phi N Phi^T``, ``Phi =
    Phi(pose, origin)`` Kelly's transition matrix
    (:func:`odokit.core.kelly.transition_matrix`).

    Examples
    --------
    >>> ground_truth_cov((0.1, 0.1, 0.2)).diagonal().round(3).tolist()
    [0.01, 0.01, 0.04]
    >>> ground_truth_cov((0.1, 0.1, 0.2), [0.0, 1.0, 0.0], [0.0, 0.0, 0.0])[0].round(3).tolist()
    [0.06, 0.0, -0.04]
    """
    s = np.asarray(gt_sigma, dtype=float)
    n: FloatArray = np.diag(s**2)
    if pose is None and origin is None:
        return n
    from odokit.core.kelly.propagation import transition_matrix  # Kelly's engine: on use

    phi = transition_matrix(
        np.zeros(3) if pose is None else pose, np.zeros(3) if origin is None else origin
    )
    out: FloatArray = n + phi @ n @ np.swapaxes(phi, -1, -2)
    return out


def standard_deviations(cov: ArrayLike) -> FloatArray:
    """The standard deviations of covariances (..., n, n), shape (..., n): the roots of the
    diagonal, a rounding-negative variance taken as 0."""
    c = np.asarray(cov, dtype=float)
    out: FloatArray = np.sqrt(np.maximum(np.diagonal(c, axis1=-2, axis2=-1), 0.0))
    return out


def correlation(cov: ArrayLike) -> FloatArray:
    """The correlation matrices of covariances (..., n, n); NaN where a standard deviation
    is 0.

    >>> correlation([[4.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])[0].tolist()
    [1.0, 0.5, nan]
    """
    c = np.asarray(cov, dtype=float)
    s = standard_deviations(c)
    with np.errstate(invalid="ignore", divide="ignore"):
        out: FloatArray = c / (s[..., :, None] * s[..., None, :])
    return np.where((s[..., :, None] == 0) | (s[..., None, :] == 0), np.nan, out)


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
    try:
        x = np.linalg.solve(p, e[..., None])[..., 0]
    except np.linalg.LinAlgError:
        raise OdokitInputError(
            "Expected the covariances scored to be invertible, got a singular one (no noise "
            "and an exact ground truth? give gt_sigma > 0)"
        ) from None
    out: FloatArray = np.einsum("...i,...i->...", e, x)
    return out


def nees_summary(values: ArrayLike | list[ArrayLike], gt_sigma: ArrayLike) -> dict[str, object]:
    """The mean and median of NEES values (one array, or a list of chunks' arrays), the
    share inside the 95 % bound of 3 degrees of freedom, their number, and the
    ground-truth sigma they were scored with (what ``odokit filter --json`` prints); no
    value: the number and the sigma only."""
    v = (
        np.concatenate([np.ravel(x) for x in values])
        if isinstance(values, list) and values
        else np.ravel(np.asarray(values, dtype=float))
    )
    sigma = np.asarray(gt_sigma, dtype=float).tolist()
    if v.size == 0:
        return {"nees_samples": 0, "gt_sigma": sigma}
    return {
        "nees_samples": int(v.size),
        "nees_mean": float(np.sum(v / v.size)),  # not v.mean(): its sum may overflow
        "nees_median": float(np.median(v)),
        "inside_95": float(np.mean(v <= CHI2_3DOF_95)),
        "gt_sigma": sigma,
    }

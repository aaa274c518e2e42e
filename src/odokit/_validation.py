"""Validation at the boundary of the public API.

Each function checks one argument once and returns it in the canonical form
(float64 numpy array); the math inside trusts its inputs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from odokit.errors import OdokitInputError

FloatArray = NDArray[np.float64]

__all__ = [
    "FloatArray",
    "as_cov",
    "as_finite",
    "as_nonnegative_scalar",
    "as_pose",
    "as_positive_scalar",
    "as_wheel_log",
    "as_wheel_model",
]

_PSD_RTOL = 1e-12


def as_finite(value: ArrayLike, name: str, ndim: int | None = None) -> FloatArray:
    """Return ``value`` as a float64 array, rejecting non-numeric or non-finite entries."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise OdokitInputError(f"Expected `{name}` to be numeric, got {value!r}") from exc
    if ndim is not None and arr.ndim != ndim:
        raise OdokitInputError(
            f"Expected `{name}` to have {ndim} dimension(s), got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.ravel()))[0])
        raise OdokitInputError(
            f"Expected `{name}` to be finite, got {arr.ravel()[bad]} at flat index {bad}"
        )
    return arr


def as_wheel_log(d_left: ArrayLike, d_right: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Per-sample wheel distances: two finite 1-D arrays of one length."""
    dl = as_finite(d_left, "d_left", ndim=1)
    dr = as_finite(d_right, "d_right", ndim=1)
    if dl.shape != dr.shape:
        raise OdokitInputError(
            f"Expected `d_left` and `d_right` to have the same length, got {dl.shape[0]} "
            f"and {dr.shape[0]}"
        )
    return dl, dr


def as_wheel_model(
    wheel_base: ArrayLike, k_left: ArrayLike, k_right: ArrayLike
) -> tuple[float, float, float]:
    """Wheel base (> 0) and the two noise constants (>= 0)."""
    return (
        as_positive_scalar(wheel_base, "wheel_base"),
        as_nonnegative_scalar(k_left, "k_left"),
        as_nonnegative_scalar(k_right, "k_right"),
    )


def as_positive_scalar(value: ArrayLike, name: str) -> float:
    """Return ``value`` as a finite float > 0."""
    arr = as_finite(value, name)
    if arr.shape != ():
        raise OdokitInputError(f"Expected `{name}` to be a scalar, got shape {arr.shape}")
    if not arr > 0.0:
        raise OdokitInputError(f"Expected `{name}` to be > 0, got {float(arr)}")
    return float(arr)


def as_nonnegative_scalar(value: ArrayLike, name: str) -> float:
    """Return ``value`` as a finite float >= 0."""
    arr = as_finite(value, name)
    if arr.shape != ():
        raise OdokitInputError(f"Expected `{name}` to be a scalar, got shape {arr.shape}")
    if not arr >= 0.0:
        raise OdokitInputError(f"Expected `{name}` to be >= 0, got {float(arr)}")
    return float(arr)


def as_pose(value: ArrayLike, name: str = "pose0") -> FloatArray:
    """Return a single pose ``[x, y, theta]`` of shape (3,)."""
    arr = as_finite(value, name)
    if arr.shape != (3,):
        raise OdokitInputError(
            f"Expected `{name}` to have shape (3,) as [x, y, theta], got {arr.shape}"
        )
    return arr


def as_cov(value: ArrayLike | None, name: str = "cov0") -> FloatArray:
    """Return a symmetric positive semi-definite 3 x 3 covariance (zeros for ``None``).

    Symmetry is checked to a relative tolerance of 1e-12 of the largest entry and the
    matrix is then symmetrised exactly; positive semi-definiteness is checked on the
    eigenvalues of the correlation-scaled matrix, so it does not depend on units.
    """
    if value is None:
        return np.zeros((3, 3))
    arr = as_finite(value, name)
    if arr.shape != (3, 3):
        raise OdokitInputError(f"Expected `{name}` to have shape (3, 3), got {arr.shape}")
    scale = float(np.max(np.abs(arr)))
    if scale == 0.0:
        return arr.copy()
    asym = float(np.max(np.abs(arr - arr.T)))
    if asym > _PSD_RTOL * scale:
        raise OdokitInputError(f"Expected `{name}` to be symmetric, got max |C - C^T| = {asym:.3g}")
    sym = 0.5 * (arr + arr.T)
    diag = np.diag(sym)
    if np.any(diag < 0.0):
        raise OdokitInputError(
            f"Expected `{name}` to be positive semi-definite, got a negative variance "
            f"{float(diag.min()):.6g} on the diagonal"
        )
    d = np.sqrt(np.where(diag > 0.0, diag, 1.0))
    corr = sym / np.outer(d, d)
    # A zero variance forces its whole row and column to be zero.
    zero = diag == 0.0
    if np.any(np.abs(sym[zero, :]) > 0.0):
        raise OdokitInputError(
            f"Expected `{name}` to be positive semi-definite, got a zero variance with a "
            "non-zero covariance in the same row"
        )
    lam = float(np.linalg.eigvalsh(corr).min())
    if lam < -1e-10:
        raise OdokitInputError(
            f"Expected `{name}` to be positive semi-definite, got an eigenvalue "
            f"{lam:.3g} of its correlation matrix"
        )
    return sym

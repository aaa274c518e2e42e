"""Input checks at the boundary of the public API (one place for every argument).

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
    "as_finite_scalar",
    "as_noise_constant",
    "as_nonnegative_scalar",
    "as_pose",
    "as_positive_scalar",
    "as_wheel_log",
    "as_wheel_model",
    "finite_result",
    "is_psd",
    "named",
    "overflow_guard",
    "quoted",
]

_PSD_RTOL = 1e-12


_NOT_REAL = (str, bytes, bool, np.bool_, complex, np.complexfloating)


def as_finite(value: ArrayLike, name: str, ndim: int | None = None) -> FloatArray:
    """Return ``value`` as a float64 array, rejecting non-numeric or non-finite entries.

    Real numbers only: booleans (``True`` is not a wheel base), strings (``"1.0"``) and
    complex numbers (whose imaginary part a cast would drop) are refused, here once for
    every argument of the API.
    """
    try:
        raw = np.asarray(value)
        kind = raw.dtype.kind
        if kind in "bUSc" or (kind == "O" and any(isinstance(v, _NOT_REAL) for v in raw.flat)):
            raise TypeError(kind)
        if kind not in "iufO":
            raise TypeError(kind)
        arr = np.asarray(raw, dtype=np.float64)
    except OverflowError as exc:  # a Python int or Decimal beyond float64 (10**400)
        raise OdokitInputError(
            f"Expected `{name}` to be finite, got {quoted(value)}: beyond float64's range "
            f"(magnitude above {np.finfo(np.float64).max:.3g})"
        ) from exc
    except (TypeError, ValueError) as exc:
        raise OdokitInputError(
            f"Expected `{name}` to be numeric (real numbers, not bool, str or complex), "
            f"got {quoted(value)}"
        ) from exc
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


def quoted(value: object, limit: int = 40) -> str:
    """``repr(value)``, at most ``limit`` characters (an error message quotes a few dozen
    characters of bad input, never a whole 10^6-digit number or array)."""
    try:
        text = repr(value)
    except Exception:  # a repr that fails (or an int too long to print) is no reason to crash
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def as_finite_scalar(value: ArrayLike, name: str) -> float:
    """Return ``value`` as a finite float (a scalar: shape ())."""
    arr = as_finite(value, name)
    if arr.shape != ():
        raise OdokitInputError(f"Expected `{name}` to be a scalar, got shape {arr.shape}")
    return float(arr)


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


# the largest noise constant whose square (a variance density) float64 still holds
MAX_NOISE_CONSTANT = float(np.sqrt(np.finfo(np.float64).max))


def as_noise_constant(value: ArrayLike, name: str) -> float:
    """Return a noise constant (a standard deviation density, >= 0) whose square is finite:
    every variance is computed from its square, so a larger one could only overflow."""
    v = as_nonnegative_scalar(value, name)
    if v >= MAX_NOISE_CONSTANT:
        raise OdokitInputError(
            f"Expected `{name}` to be a noise constant below {MAX_NOISE_CONSTANT:.3g} (its "
            f"square is a variance, finite in float64), got {v:.3g}"
        )
    return v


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

    Both checks are to rounding, relative to the matrix's size: symmetry to ``1e-12`` of
    the largest entry (the matrix is then symmetrised exactly), positive
    semi-definiteness by :func:`is_psd` (smallest eigenvalue at least ``-1e-12`` times the
    2-norm). Rounding in the products that produce a covariance (``Phi P Phi^T``, the
    Joseph form of a correction) perturbs its eigenvalues by a few ulp of its norm per
    operation, whatever its units, so a covariance that odokit computed itself (a rank-one
    prior corrected with a fix, say) always passes; a negative variance larger than that
    does not.
    """
    if value is None:
        return np.zeros((3, 3))
    arr = as_finite(value, name)
    if arr.shape != (3, 3):
        raise OdokitInputError(f"Expected `{name}` to have shape (3, 3), got {arr.shape}")
    scale = float(np.max(np.abs(arr)))
    if scale == 0.0:
        return arr.copy()
    with np.errstate(over="ignore"):  # |C - C^T| of entries near the float64 limit
        asym = float(np.max(np.abs(0.5 * arr - 0.5 * arr.T))) * 2.0
    if asym > _PSD_RTOL * scale:
        raise OdokitInputError(f"Expected `{name}` to be symmetric, got max |C - C^T| = {asym:.3g}")
    sym = 0.5 * arr + 0.5 * arr.T  # not 0.5 (C + C^T): that overflows near the limit
    if not is_psd(sym, _PSD_RTOL):
        lam = np.linalg.eigvalsh(sym)
        raise OdokitInputError(
            f"Expected `{name}` to be positive semi-definite, got an eigenvalue "
            f"{lam[0]:.3g} (the largest is {lam[-1]:.3g}; tolerance {_PSD_RTOL:g} of it)"
        )
    return sym


def named(*names: str) -> str:
    """Argument names for a message: ```a`, `b` and `c```."""
    q = [f"`{n}`" for n in names]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " and " + q[-1]


def overflow_guard() -> np.errstate:
    """Silence float64 overflow inside a computation whose result :func:`finite_result`
    then checks (one clear error instead of RuntimeWarnings and a NaN)."""
    return np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore")


def finite_result(value: ArrayLike, what: str, names: str, hint: str = "") -> FloatArray:
    """Return ``value`` as a float64 array if every entry is finite; else raise.

    ``what`` names the result ("covariance", "pose"), ``names`` the inputs it was computed
    from and ``hint`` (appended) how the result grows with them. Finite inputs whose
    result overflows float64 (``--move 1e300,1e300``, ``--wheel-base 1e-300``) are refused
    here, not printed as NaN.
    """
    arr = np.asarray(value, dtype=np.float64)
    if np.all(np.isfinite(arr)):
        return arr
    bad = np.flatnonzero(~np.isfinite(arr.ravel()))
    raise OdokitInputError(
        f"Expected {names} to give a finite {what}, got one that overflows float64 "
        f"({arr.ravel()[bad[0]]} at flat index {int(bad[0])}): every result must stay below "
        f"{np.finfo(np.float64).max:.3g} in magnitude{hint}"
    )


def is_psd(cov: FloatArray, rtol: float = 64 * float(np.finfo(np.float64).eps)) -> bool:
    """Whether a symmetric (..., n, n) matrix is positive semi-definite within rounding:
    its smallest eigenvalue at least ``-rtol`` times its largest absolute eigenvalue (the
    2-norm). Rounding in computing an n x n covariance perturbs eigenvalues by a few ulp of
    the norm; 64 eps (1.4e-14) allows for the products and sums that produced it."""
    c = np.asarray(cov, dtype=np.float64)
    # the test is scale-free: scale each matrix to its largest entry first, so that
    # entries near the float64 limit neither overflow nor stall the eigensolver
    scale = np.max(np.abs(c), axis=(-2, -1), keepdims=True)
    big = scale > 1.0
    c = np.where(big, c / np.where(big, scale, 1.0), c)
    lam = np.linalg.eigvalsh(0.5 * c + 0.5 * np.swapaxes(c, -1, -2))
    norm = np.max(np.abs(lam), axis=-1)
    # below the smallest normal float rounding is absolute (subnormals): allow that much
    return bool(np.all(lam[..., 0] >= -rtol * norm - np.finfo(np.float64).tiny))

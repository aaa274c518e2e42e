"""Exact mean and covariance of the pose under the continuous wheel-noise model.

No linearization. The pose is written with a complex position ``Z = x + i y`` and the
heading ``T``. Composing two independent motions, the second seen from the first's end,
``Z = Z_a + exp(i T_a) Z_b``, ``T = T_a + T_b``, maps a small set of moments of each part
to those of the whole exactly::

    E1 = E[e^{iT}], E2 = E[e^{2iT}], Mz = E[Z], Mt = E[T], Mtt = E[T^2],
    Mzc = E[Z conj(Z)], Mzz = E[Z^2], Mzt = E[Z T],
    Q1 = E[Z e^{-iT}], Q2 = E[Z e^{iT}], R1 = E[T e^{iT}]

(the rules are in :func:`_compose`; for instance ``Mz = Mz_a + E1_a Mz_b`` and
``Mzz = Mzz_a + 2 Q2_a Mz_b + E2_a Mzz_b``). A move is split into ``2**levels`` equal
partitions; one partition's moments are Gaussian expectations of its exact arc (wheel
errors of variance ``k^2 |d|``, Chong & Kleeman eq. 4) evaluated by Gauss-Hermite
quadrature, whose error is far below rounding for a partition this small; ``levels``
doublings then give the move. As ``levels`` grows this converges (as ``2**-levels``) to
the continuous model the Monte Carlo converges to; the result is Richardson's
extrapolation of ``levels`` and ``levels - 1`` and carries their difference as a
(conservative) error bound. The initial pose is
``N(pose0, cov0)``, whose moments are exact (Gaussian integration by parts:
``E[X e^{iT}] = (E[X] + i Cov(X, T)) E[e^{iT}]``).

World-frame covariance; ``theta`` accumulated (its mean is exact: the heading is Gaussian).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from odokit._validation import (
    FloatArray,
    as_cov,
    as_pose,
    as_wheel_log,
)
from odokit.core._special import sinc
from odokit.core.error_model import WheelNoise, wheel_model
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

__all__ = ["ExactMoments", "exact_moments"]

_M = ("E1", "E2", "Mz", "Mt", "Mtt", "Mzc", "Mzz", "Mzt", "Q1", "Q2", "R1")
_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(9)  # probabilists' Hermite, weight e^-x^2/2
_GH_W = _GH_W / np.sqrt(2 * np.pi)


@dataclass(frozen=True)
class ExactMoments:
    """Exact mean pose (3,) and covariance (3, 3), with the discretization error estimate.

    ``pose`` is the expected pose ``E[x, y, theta]``, not the noise-free end pose.
    """

    pose: FloatArray
    cov: FloatArray
    error: float  # max |difference| to the result with half the partitions, relative

    @property
    def mean(self) -> FloatArray:
        """Deprecated name of :attr:`pose` (one name per concept: ``pose`` and ``cov``)."""
        warnings.warn(
            "`.mean` is now `.pose`; `.mean` goes in odokit 0.3", DeprecationWarning, stacklevel=2
        )
        return self.pose


def _compose(a: dict[str, complex], b: dict[str, complex]) -> dict[str, complex]:
    """Moments of ``a`` followed by ``b`` (independent; ``b`` in ``a``'s end frame)."""
    return {
        "E1": a["E1"] * b["E1"],
        "E2": a["E2"] * b["E2"],
        "Mz": a["Mz"] + a["E1"] * b["Mz"],
        "Mt": a["Mt"] + b["Mt"],
        "Mtt": a["Mtt"] + 2 * a["Mt"] * b["Mt"] + b["Mtt"],
        "Mzc": a["Mzc"] + a["Q1"] * np.conj(b["Mz"]) + np.conj(a["Q1"]) * b["Mz"] + b["Mzc"],
        "Mzz": a["Mzz"] + 2 * a["Q2"] * b["Mz"] + a["E2"] * b["Mzz"],
        "Mzt": a["Mzt"] + a["Mz"] * b["Mt"] + a["R1"] * b["Mz"] + a["E1"] * b["Mzt"],
        "Q1": a["Q1"] * np.conj(b["E1"]) + b["Q1"],
        "Q2": a["Q2"] * b["E1"] + a["E2"] * b["Q2"],
        "R1": a["R1"] * b["E1"] + a["E1"] * b["R1"],
    }


def _partition(ds: float, a: float, q: FloatArray) -> dict[str, complex]:
    """Moments of one exact arc whose (length, turn) is Gaussian: mean (ds, a), cov q."""
    lam, vec = np.linalg.eigh(q)
    s = vec * np.sqrt(np.clip(lam, 0.0, None))
    u, v = np.meshgrid(_GH_X, _GH_X, indexing="ij")
    w = np.outer(_GH_W, _GH_W)
    d = ds + s[0, 0] * u + s[0, 1] * v
    t = a + s[1, 0] * u + s[1, 1] * v
    z = d * sinc(0.5 * t) * np.exp(0.5j * t)
    e1 = np.exp(1j * t)
    vals = {
        "E1": e1,
        "E2": e1 * e1,
        "Mz": z,
        "Mt": t,
        "Mtt": t * t,
        "Mzc": z * np.conj(z),
        "Mzz": z * z,
        "Mzt": z * t,
        "Q1": z / e1,
        "Q2": z * e1,
        "R1": t * e1,
    }
    return {k: complex(np.sum(w * x)) for k, x in vals.items()}


def _initial(pose: FloatArray, cov: FloatArray) -> dict[str, complex]:
    """Moments of a Gaussian pose (exact)."""
    mz = complex(pose[0], pose[1])
    mt = float(pose[2])
    vt = float(cov[2, 2])
    czt = complex(cov[0, 2], cov[1, 2])  # Cov(Z, T)
    e1 = np.exp(1j * mt - vt / 2)
    return {
        "E1": e1,
        "E2": np.exp(2j * mt - 2 * vt),
        "Mz": mz,
        "Mt": mt,
        "Mtt": mt * mt + vt,
        "Mzc": abs(mz) ** 2 + cov[0, 0] + cov[1, 1],
        "Mzz": mz * mz + (cov[0, 0] - cov[1, 1] + 2j * cov[0, 1]),
        "Mzt": mz * mt + czt,
        "Q1": (mz - 1j * czt) * np.conj(e1),
        "Q2": (mz + 1j * czt) * e1,
        "R1": (mt + 1j * vt) * e1,
    }


def _moments_of(m: dict[str, complex]) -> tuple[FloatArray, FloatArray]:
    mz, mt = m["Mz"], m["Mt"].real
    exx = 0.5 * (m["Mzc"].real + m["Mzz"].real)
    eyy = 0.5 * (m["Mzc"].real - m["Mzz"].real)
    exy = 0.5 * m["Mzz"].imag
    mean = np.array([mz.real, mz.imag, mt])
    cov = np.array(
        [
            [exx - mz.real**2, exy - mz.real * mz.imag, m["Mzt"].real - mz.real * mt],
            [exy - mz.real * mz.imag, eyy - mz.imag**2, m["Mzt"].imag - mz.imag * mt],
            [m["Mzt"].real - mz.real * mt, m["Mzt"].imag - mz.imag * mt, m["Mtt"].real - mt * mt],
        ]
    )
    return mean, cov


def _path(
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    kl: float,
    kr: float,
    p0: FloatArray,
    c0: FloatArray,
    levels: int,
) -> tuple[FloatArray, FloatArray]:
    m = _initial(p0, c0)
    n = 2.0**levels
    for left, right in zip(dl, dr, strict=True):
        ql, qr = kl * kl * abs(left) / n, kr * kr * abs(right) / n
        q = np.array(
            [[(ql + qr) / 4, (qr - ql) / (2 * b)], [(qr - ql) / (2 * b), (ql + qr) / (b * b)]]
        )
        seg = _partition(0.5 * (left + right) / n, (right - left) / (b * n), q)
        for _ in range(levels):
            seg = _compose(seg, seg)
        m = _compose(m, seg)
    return _moments_of(m)


def exact_moments(
    d_left: ArrayLike,
    d_right: ArrayLike,
    wheel_base: float | DiffDrive,
    k_left: float = 0.0,
    k_right: float = 0.0,
    pose0: ArrayLike = (0.0, 0.0, 0.0),
    cov0: ArrayLike | None = None,
    *,
    noise: WheelNoise | None = None,
    levels: int | None = None,
) -> ExactMoments:
    """Exact mean and covariance of the end pose after the moves (module docstring).

    Parameters as :func:`odokit.dead_reckon`; ``levels``: each move in ``2**levels``
    partitions. By default the best of 12, 15 and 18 (the smallest error estimate): more
    doublings shrink the discretization error, but the raw second moments cancel more
    when the noise is tiny; the estimate (about 1e-7 relative for k >= 1e-3 m^1/2 on paths
    of metres) sees both.

    Examples
    --------
    Chong & Kleeman Table 7 (II): first order says std x = 1.5223 m; exactly it is 1.0999
    (the paper's simulation: 1.1008):

    >>> r = exact_moments([15.0], [10.0], 0.4, 0.1, 0.1)
    >>> round(float(np.sqrt(r.cov[0, 0])), 4)
    1.0999
    """
    dl, dr = as_wheel_log(d_left, d_right)
    b, kl, kr = wheel_model(wheel_base, k_left, k_right, noise)
    p0 = as_pose(pose0, "pose0")
    c0 = as_cov(cov0, "cov0")
    if levels is None:
        best = min(
            (_extrapolated(dl, dr, b, kl, kr, p0, c0, lv) for lv in (12, 15, 18)),
            key=lambda r: r.error,
        )
        return best
    if isinstance(levels, bool) or not isinstance(levels, int) or not 2 <= levels <= 40:
        raise OdokitInputError(f"Expected `levels` in 2..40, got {levels!r}")
    return _extrapolated(dl, dr, b, kl, kr, p0, c0, levels)


def _extrapolated(
    dl: FloatArray,
    dr: FloatArray,
    b: float,
    kl: float,
    kr: float,
    p0: FloatArray,
    c0: FloatArray,
    levels: int,
) -> ExactMoments:
    # The partition model converges as 1 / 2**levels: Richardson's extrapolation from
    # levels and levels - 1 removes that term; their difference bounds what is left.
    mean1, cov1 = _path(dl, dr, b, kl, kr, p0, c0, levels)
    mean2, cov2 = _path(dl, dr, b, kl, kr, p0, c0, levels - 1)
    mean, cov = 2 * mean1 - mean2, 2 * cov1 - cov2
    scale = max(float(np.abs(cov).max()), 1e-300)
    err = max(
        float(np.abs(cov1 - cov2).max()) / scale,
        float(np.abs(mean1 - mean2).max()) / max(float(np.abs(mean).max()), 1e-300),
    )
    return ExactMoments(mean, 0.5 * (cov + cov.T), err)

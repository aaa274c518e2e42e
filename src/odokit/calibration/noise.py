"""Maximum-likelihood fit of the wheel-noise constants ``k_left``, ``k_right`` (eq. 4).

Chong & Kleeman (section 6.3) chose ``k_L``, ``k_R`` by trial and error so that the model's
95 % ellipses matched the end-point scatter of 60 repeated runs. Here they are estimated:
the end-point error of run ``i`` (true minus odometry, after systematic calibration) is
modelled as ``N(mu_g, S_i)`` with ``S_i = k_L^2 A_i + k_R^2 B_i + S_gt`` -- the first-order
covariance is linear in the two variances (``A_i``, ``B_i`` from :func:`odokit.dead_reckon`
with unit constants on run ``i``'s own wheel distances) -- and a mean ``mu_g`` per group of
repeated runs (the residual systematic error of that path). The means are integrated out
(restricted maximum likelihood, REML), which removes the bias of plugging in sample means;
the 95 % intervals are profile-likelihood intervals (deviance rise of chi2_1(0.95) =
3.841), each constant's interval maximising over the other.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize, minimize_scalar

from odokit.calibration.runs import as_gt_sigma
from odokit.core.checks import FloatArray, as_finite, as_positive_scalar, as_wheel_log
from odokit.core.dead_reckoning import dead_reckon
from odokit.core.error_model import WheelNoise
from odokit.core.stats import CHI2_1DOF_95, ground_truth_cov
from odokit.errors import OdokitInputError

__all__ = ["NoiseFit", "NoiseGroup", "fit_noise", "group_from_runs"]


@dataclass(frozen=True)
class NoiseGroup:
    """Repeated runs of one path: end-point errors and their unit model covariances."""

    errors: FloatArray  # (n, 3)
    a: FloatArray  # (n, 3, 3): covariance for k_left = 1, k_right = 0
    b: FloatArray  # (n, 3, 3): covariance for k_left = 0, k_right = 1


@dataclass(frozen=True)
class NoiseFit:
    k_left: float
    k_right: float
    k_left_ci: tuple[float, float]
    k_right_ci: tuple[float, float]
    runs: int
    deviance: float

    @property
    def model(self) -> WheelNoise:
        """The fitted constants as the error model."""
        return WheelNoise(self.k_left, self.k_right)

    def as_dict(self) -> dict[str, object]:
        return {
            "k_left": self.k_left,
            "k_right": self.k_right,
            "k_left_ci": list(self.k_left_ci),
            "k_right_ci": list(self.k_right_ci),
            "runs": self.runs,
        }


def group_from_runs(
    errors: FloatArray, wheels: Sequence[tuple[FloatArray, FloatArray]], wheel_base: float
) -> NoiseGroup:
    """A group from end-point errors (n, 3) and each run's wheel distances."""
    if not isinstance(wheels, Sequence) or not all(
        isinstance(w, Sequence) and len(w) == 2 for w in wheels
    ):
        raise OdokitInputError(
            "Expected `wheels` to be a sequence of (d_left, d_right) pairs, one per run"
        )
    e = as_finite(errors, "errors")
    if e.shape != (len(wheels), 3):
        raise OdokitInputError(
            f"Expected `errors` of shape ({len(wheels)}, 3), one row per run, got {e.shape}"
        )
    b_ = as_positive_scalar(wheel_base, "wheel_base")
    logs = [as_wheel_log(dl, dr) for dl, dr in wheels]
    _check_repeats(logs)
    a = np.array([dead_reckon(dl, dr, b_, 1.0, 0.0, engine="numpy").cov for dl, dr in logs])
    b = np.array([dead_reckon(dl, dr, b_, 0.0, 1.0, engine="numpy").cov for dl, dr in logs])
    return NoiseGroup(e, a, b)


# a group's runs repeat one path: their wheels' total distances agree to this share of the
# travel (the bundled squares' and circles' to 0.3 %; lines and turns mixed differ by 100 %+)
REPEAT_TOLERANCE = 0.1


def _check_repeats(logs: Sequence[tuple[FloatArray, FloatArray]]) -> None:
    """Refuse a group whose runs do not repeat one path: the fit gives them one mean end
    error (the path's systematic error), which runs of other paths do not share."""
    if len(logs) < 2:
        return
    ends = np.array([[dl.sum(), dr.sum()] for dl, dr in logs])
    travel = float(np.abs(ends).sum(axis=1).mean())
    spread = float(np.abs(ends - ends.mean(axis=0)).max()) / travel if travel > 0 else 0.0
    if spread > REPEAT_TOLERANCE:
        raise OdokitInputError(
            f"Expected `wheels` to repeat one path, got runs whose wheel distances differ by "
            f"{100 * spread:.0f} % of their travel: a group is the repeats of one path (one "
            "--csv, or one set's runs of one sense; lines and turns mixed are not)"
        )


def _deviance(v: FloatArray, groups: Sequence[NoiseGroup], floor: FloatArray) -> float:
    """-2 log restricted likelihood (up to a constant) at variances ``v = (kL^2, kR^2)``."""
    total = 0.0
    for g in groups:
        s = v[0] * g.a + v[1] * g.b + floor
        try:
            lc = np.linalg.cholesky(s)
        except np.linalg.LinAlgError:
            return math.inf
        inv = np.linalg.inv(s)
        w = inv.sum(axis=0)  # sum of S_i^-1
        mu = np.linalg.solve(w, np.einsum("nij,nj->i", inv, g.errors))  # GLS mean
        r = g.errors - mu
        total += float(2 * np.log(np.diagonal(lc, axis1=1, axis2=2)).sum())
        total += float(np.einsum("ni,nij,nj->", r, inv, r))
        total += float(np.linalg.slogdet(w)[1])  # REML: the mean integrated out
    return total


def _intervals(
    groups: Sequence[NoiseGroup], floor: FloatArray, v0: float, v_hat: FloatArray, d_min: float
) -> list[tuple[float, float]]:
    """95 % profile-likelihood intervals of ``k_left``, ``k_right`` (module docstring)."""

    def profile(i: int, vi: float) -> float:
        other = 1 - i

        def f(z: float) -> float:
            v = np.empty(2)
            v[i], v[other] = vi, v0 * math.exp(z)
            return _deviance(v, groups, floor)

        res = minimize_scalar(
            f,
            bounds=(math.log(v_hat[other] / v0) - 12, math.log(v_hat[other] / v0) + 12),
            method="bounded",
            options={"xatol": 1e-9},
        )
        return float(res.fun) - d_min - CHI2_1DOF_95

    cis = []
    for i in range(2):
        k_hat = math.sqrt(v_hat[i])

        def g(k: float, i: int = i) -> float:
            return profile(i, k * k)

        lo = 0.0
        if g(k_hat * 1e-6) > 0:
            lo = brentq(g, k_hat * 1e-6, k_hat, xtol=k_hat * 1e-9)
        hi_b = k_hat * 2
        for _ in range(60):  # the deviance rises without bound as k grows (the runs' spread)
            if g(hi_b) >= 0:
                break
            hi_b *= 2
        else:
            raise OdokitInputError(
                "the noise fit's likelihood does not bound the constants from above; the "
                "runs' end-point errors do not determine them"
            )
        hi = brentq(g, k_hat, hi_b, xtol=k_hat * 1e-9)
        cis.append((lo, hi))
    return cis


def fit_noise(
    groups: Sequence[NoiseGroup], gt_sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)
) -> NoiseFit:
    """ML (REML) estimates of ``k_left``, ``k_right`` with 95 % profile intervals."""
    if not isinstance(groups, Sequence) or not all(isinstance(g, NoiseGroup) for g in groups):
        raise OdokitInputError(
            "Expected `groups` to be a sequence of NoiseGroup (see `group_from_runs`)"
        )
    sigma = as_gt_sigma(gt_sigma)
    groups = [g for g in groups if g.errors.shape[0] > 0]
    n = sum(g.errors.shape[0] for g in groups)
    if n < 3 or all(g.errors.shape[0] < 2 for g in groups):
        raise OdokitInputError(
            "a noise fit needs repeated runs (at least 2 per group, one group per set or "
            f"--csv, and 3 in all), got {n} in {len(groups)} groups"
        )
    floor = ground_truth_cov(sigma) + 1e-18 * np.eye(3)
    # scale: variances that explain the spread of the errors with the unit covariances
    spread = np.mean([np.var(g.errors, axis=0).sum() for g in groups if len(g.errors) > 1])
    unit = float(np.mean([np.trace(g.a[0] + g.b[0]) for g in groups]))
    if not unit > 0:
        raise OdokitInputError(
            "Expected the runs of `groups` to move (their unit covariances are zero): a noise "
            "fit needs wheel distances"
        )
    v0 = max(spread / unit, 1e-16)

    def dev_log(z: FloatArray) -> float:
        return _deviance(v0 * np.exp(z), groups, floor)

    best = minimize(
        dev_log,
        np.zeros(2),
        method="Nelder-Mead",
        options={"xatol": 1e-10, "fatol": 1e-10, "maxiter": 4000},
    )
    v_hat = v0 * np.exp(best.x)
    d_min = float(best.fun)

    cis = _intervals(groups, floor, v0, v_hat, d_min)
    return NoiseFit(math.sqrt(v_hat[0]), math.sqrt(v_hat[1]), cis[0], cis[1], n, d_min)

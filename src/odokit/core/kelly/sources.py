"""Error sources of Kelly's engine besides the wheel noise (:mod:`odokit.core.error_model`).

Each gives, per sample, the variances of its (distance, heading) input errors spread
uniformly along the sample's arc, or (for :class:`Quantization`) terms at sample points;
independent sources add (:class:`~odokit.core.error_model.ErrorModel`, built with ``+``).
Units as in :mod:`odokit.core.kelly.propagation`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from odokit.core import _sym
from odokit.core.checks import FloatArray, as_finite, as_nonnegative_scalar
from odokit.core.error_model import Densities, DensitySource, ErrorModel, ErrorSource
from odokit.core.kinematics import arc_wheel_jacobians, transport
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

__all__ = [
    "CorrelatedEncoderGyro",
    "EncoderNoise",
    "GyroNoise",
    "InputDensity",
    "Quantization",
]


@dataclass(frozen=True)
class EncoderNoise(DensitySource):
    """Distance-proportional random walk of the distance input: ``sigma_vv = alpha |V|``
    (Kelly Table 1), i.e. variance ``alpha |ds|`` per sample; ``alpha`` in m."""

    alpha: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", as_nonnegative_scalar(self.alpha, "alpha"))

    def densities(self, traj: Trajectory) -> Densities:
        z = np.zeros_like(traj.ds)
        return self.alpha * np.abs(traj.ds), z, z

    def scaled(self, f: float) -> EncoderNoise:
        return EncoderNoise(self.alpha * f)

    def parameters(self) -> dict[str, float]:
        return {"encoder_alpha": self.alpha}


@dataclass(frozen=True)
class GyroNoise(DensitySource):
    """White gyro rate noise of constant density ``sigma_gg`` (rad^2/s, Kelly Table 1):
    heading variance ``density * dt`` per sample."""

    density: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "density", as_nonnegative_scalar(self.density, "density"))

    def densities(self, traj: Trajectory) -> Densities:
        dt = traj.durations("GyroNoise")
        z = np.zeros_like(traj.ds)
        return z, z, self.density * dt

    def scaled(self, f: float) -> GyroNoise:
        return GyroNoise(self.density * f)

    def parameters(self) -> dict[str, float]:
        return {"gyro_density": self.density}


@dataclass(frozen=True)
class CorrelatedEncoderGyro(DensitySource):
    """Encoder and gyro noise with correlation coefficient ``correlation`` in [-1, 1]."""

    alpha: float = 0.0
    density: float = 0.0
    correlation: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", as_nonnegative_scalar(self.alpha, "alpha"))
        object.__setattr__(self, "density", as_nonnegative_scalar(self.density, "density"))
        rho = float(as_finite(self.correlation, "correlation"))
        if not -1.0 <= rho <= 1.0:
            raise OdokitInputError(f"Expected `correlation` in [-1, 1], got {rho}")

    def densities(self, traj: Trajectory) -> Densities:
        q_ss = self.alpha * np.abs(traj.ds)
        q_tt = self.density * traj.durations("CorrelatedEncoderGyro")
        return q_ss, self.correlation * np.sqrt(q_ss * q_tt), q_tt

    def scaled(self, f: float) -> CorrelatedEncoderGyro:
        return CorrelatedEncoderGyro(self.alpha * f, self.density * f, self.correlation)

    def parameters(self) -> dict[str, float]:
        return {
            "encoder_alpha": self.alpha,
            "gyro_density": self.density,
            "correlation": self.correlation,
        }


@dataclass(frozen=True)
class InputDensity(DensitySource):
    """A user-supplied spectral density of the (distance, heading) input errors.

    ``q`` is an array of shape (N, 2, 2), or a callable of the samples' mid times (or mid
    path lengths, ``per="length"``) returning one, in units per second (``per="time"``:
    m^2/s, m rad/s, rad^2/s) or per metre of path (``per="length"``). Each sample gets
    ``q * dt`` (or ``q * |ds|``), spread uniformly along it.
    """

    q: FloatArray | Callable[[FloatArray], ArrayLike]
    per: str = "time"

    def __post_init__(self) -> None:
        if self.per not in ("time", "length"):
            raise OdokitInputError(f"Expected `per` to be 'time' or 'length', got {self.per!r}")

    def _q(self, traj: Trajectory) -> FloatArray:
        w = traj.durations("InputDensity") if self.per == "time" else np.abs(traj.ds)
        if callable(self.q):
            mid = np.cumsum(w) - 0.5 * w
            q = as_finite(self.q(mid), "q(...)")
        else:
            q = as_finite(self.q, "q")
        if q.shape != (traj.n, 2, 2):
            raise OdokitInputError(f"Expected `q` to have shape ({traj.n}, 2, 2), got {q.shape}")
        if (
            np.any(q[:, 0, 0] < 0)
            or np.any(q[:, 1, 1] < 0)
            or np.any(q[:, 0, 1] ** 2 > q[:, 0, 0] * q[:, 1, 1] * (1 + 1e-12))
            or np.any(np.abs(q[:, 0, 1] - q[:, 1, 0]) > 1e-12 * np.abs(q).max(initial=0.0))
        ):
            raise OdokitInputError("Expected every `q[i]` to be symmetric positive semi-definite")
        return q * w[:, None, None]

    def densities(self, traj: Trajectory) -> Densities:
        q = self._q(traj)
        return q[:, 0, 0], q[:, 0, 1], q[:, 1, 1]

    def scaled(self, f: float) -> InputDensity:
        if callable(self.q):
            fn = self.q
            return InputDensity(lambda t: np.asarray(fn(t)) * f, self.per)
        return InputDensity(np.asarray(self.q) * f, self.per)

    def parameters(self) -> dict[str, float]:
        return {}


@dataclass(frozen=True)
class Quantization:
    """Encoder quantization: the cumulative counts are rounded, so every count reading has a
    uniform error of variance ``res**2 / 12`` (``res`` the distance of one tick, m),
    independent between readings.

    It is not a random walk: a sample's increment error is the difference of two readings'
    errors, so the heading error stays bounded. With ``W_i`` the arc Jacobian of sample
    ``i`` and ``R`` the reading covariance, summation by parts gives
    ``P_N = Phi(N,1) W_1 R W_1^T Phi^T + sum_i Phi(N,i+1) D_i R D_i^T Phi^T + W_N R W_N^T``
    with ``D_i = Phi(i+1, i) W_i - W_{i+1}``; the last term is the current reading's own
    error and is not propagated.
    """

    res_left: float
    res_right: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "res_left", as_nonnegative_scalar(self.res_left, "res_left"))
        object.__setattr__(self, "res_right", as_nonnegative_scalar(self.res_right, "res_right"))

    def _w(self, traj: Trajectory) -> FloatArray:
        """Arc Jacobians w.r.t. the wheel distances, world frame, shape (N, 3, 2)."""
        if traj.wheel_base is None:
            raise OdokitInputError("Quantization needs a trajectory built from wheels")
        return arc_wheel_jacobians(traj.poses[:-1, 2], traj.ds, traj.dtheta, traj.wheel_base)

    def _sandwich(self, m: FloatArray) -> FloatArray:
        r = np.array([self.res_left**2, self.res_right**2]) / 12.0
        p = np.einsum("nik,k,njk->nij", m, r, m)
        return np.array(_sym.from_matrix(p))

    def increments(self, traj: Trajectory) -> FloatArray:
        w = self._w(traj)
        if traj.n == 0:
            return np.zeros((6, 0))
        # D_i = Phi(i+1, i) W_i - W_{i+1}: W of sample i carried across sample i+1
        d = traj.poses[2:, :2] - traj.poses[1:-1, :2]
        moved = transport(w[:-1], d[:, 0], d[:, 1])
        inc = np.empty((traj.n, 3, 2))
        inc[0] = w[0]
        inc[1:] = moved - w[1:]
        return self._sandwich(inc)

    def current(self, traj: Trajectory) -> FloatArray | None:
        return self._sandwich(self._w(traj))

    def scaled(self, f: float) -> Quantization:
        return Quantization(self.res_left * math.sqrt(f), self.res_right * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"res_left": self.res_left, "res_right": self.res_right}

    def __add__(self, other: ErrorSource | ErrorModel) -> ErrorModel:
        return ErrorModel((self,)) + other

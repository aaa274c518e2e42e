"""Trajectories and error sources of Kelly's general engine (:mod:`odokit.covariance.kelly`).

A :class:`Trajectory` is a sequence of constant-curvature samples with their poses (and
durations for time-based sources). Each error source gives, per sample, the variances of
its (distance, heading) input errors spread uniformly along the sample's arc, or (for
:class:`Quantization`) terms at sample points; independent sources add (:class:`ErrorModel`,
built with ``+``). Units as in :mod:`odokit.covariance.kelly`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from odokit._validation import (
    FloatArray,
    as_finite,
    as_nonnegative_scalar,
    as_pose,
    as_positive_scalar,
    as_wheel_log,
)
from odokit.covariance import _sym
from odokit.covariance.chong_kleeman import input_covariance_body, wheel_densities
from odokit.errors import OdokitInputError
from odokit.kinematics import _integrate, arc_input_jacobians

__all__ = [
    "CorrelatedEncoderGyro",
    "EncoderNoise",
    "ErrorModel",
    "ErrorSource",
    "GyroNoise",
    "InputDensity",
    "Quantization",
    "Trajectory",
    "WheelRandomWalk",
]

Densities = tuple[FloatArray, FloatArray, FloatArray]


@dataclass(frozen=True)
class Trajectory:
    """Samples of constant-curvature motion and their poses.

    Attributes
    ----------
    poses : ndarray, shape (N + 1, 3)
    ds, dtheta : ndarray, shape (N,)
        Arc length and turn of each sample.
    dt : ndarray, shape (N,) or None
        Duration of each sample, s (needed by time-based sources).
    d_left, d_right : ndarray, shape (N,) or None
        Wheel distances, when the trajectory comes from wheels.
    wheel_base : float or None
    """

    poses: FloatArray
    ds: FloatArray
    dtheta: FloatArray
    dt: FloatArray | None = None
    d_left: FloatArray | None = field(default=None, repr=False)
    d_right: FloatArray | None = field(default=None, repr=False)
    wheel_base: float | None = None

    @property
    def n(self) -> int:
        return int(self.ds.shape[0])

    @classmethod
    def from_wheels(
        cls,
        d_left: ArrayLike,
        d_right: ArrayLike,
        wheel_base: float,
        pose0: ArrayLike = (0.0, 0.0, 0.0),
        *,
        dt: ArrayLike | None = None,
        speed: float | None = None,
    ) -> Trajectory:
        """From per-sample wheel distances; durations from ``dt`` or a constant ``speed``."""
        dl, dr = as_wheel_log(d_left, d_right)
        b = as_positive_scalar(wheel_base, "wheel_base")
        ds, dth = 0.5 * (dl + dr), (dr - dl) / b
        p = _integrate(dl, dr, b, as_pose(pose0))
        return cls(p, ds, dth, _durations(ds, dt, speed), dl, dr, b)

    @classmethod
    def from_increments(
        cls,
        ds: ArrayLike,
        dtheta: ArrayLike,
        pose0: ArrayLike = (0.0, 0.0, 0.0),
        *,
        dt: ArrayLike | None = None,
        speed: float | None = None,
    ) -> Trajectory:
        """From per-sample distances and heading changes (any odometry, e.g. a gyro)."""
        d = as_finite(ds, "ds", ndim=1)
        t = as_finite(dtheta, "dtheta", ndim=1)
        if d.shape != t.shape:
            raise OdokitInputError(
                f"Expected `ds` and `dtheta` to have the same length, got {d.shape[0]} and "
                f"{t.shape[0]}"
            )
        # an arc of length ds and turn dtheta is the wheel move ds -/+ dtheta B / 2 (B = 1)
        p = _integrate(d - 0.5 * t, d + 0.5 * t, 1.0, as_pose(pose0))
        return cls(p, d, t, _durations(d, dt, speed))

    def durations(self, who: str) -> FloatArray:
        if self.dt is None:
            raise OdokitInputError(
                f"{who} is a time-based error source: give the trajectory `dt` (sample "
                "durations) or a constant `speed`"
            )
        return self.dt


def _durations(ds: FloatArray, dt: ArrayLike | None, speed: float | None) -> FloatArray | None:
    if dt is not None and speed is not None:
        raise OdokitInputError("Give either `dt` or `speed`, not both")
    if speed is not None:
        v = as_positive_scalar(speed, "speed")
        return np.abs(ds) / v
    if dt is None:
        return None
    d = as_finite(dt, "dt")
    d = np.broadcast_to(d, ds.shape).astype(np.float64) if d.ndim == 0 else d
    if d.shape != ds.shape:
        raise OdokitInputError(f"Expected `dt` to have shape {ds.shape}, got {d.shape}")
    if np.any(d < 0.0):
        raise OdokitInputError("Expected `dt` to be >= 0 (sample durations, s)")
    return d


# ------------------------------------------------------------------------ error sources
class ErrorSource(Protocol):
    """What the engine asks of a source (all sources are frozen dataclasses)."""

    def increments(self, traj: Trajectory) -> FloatArray:
        """World-frame covariance added by each sample, six components, shape (6, N)."""
        ...

    def current(self, traj: Trajectory) -> FloatArray | None:
        """A term added to ``P_k`` (k >= 1) and not propagated, or None; shape (6, N)."""
        ...

    def scaled(self, f: float) -> ErrorSource:
        """The source with all its variances multiplied by ``f``."""
        ...

    def parameters(self) -> dict[str, float]:
        """Its parameters by name (for reports and the CLI)."""
        ...


class _Source:
    """Helpers shared by the density sources."""

    def densities(self, traj: Trajectory) -> Densities:  # pragma: no cover - abstract
        raise NotImplementedError

    def increments(self, traj: Trajectory) -> FloatArray:
        body = input_covariance_body(traj.ds, traj.dtheta, *self.densities(traj))
        h0 = traj.poses[:-1, 2]
        return np.array(_sym.rotate(body, np.cos(h0), np.sin(h0)))

    def current(self, traj: Trajectory) -> FloatArray | None:
        return None

    def __add__(self, other: ErrorSource | ErrorModel) -> ErrorModel:
        return ErrorModel((self,)) + other  # type: ignore[arg-type]


@dataclass(frozen=True)
class WheelRandomWalk(_Source):
    """Chong & Kleeman eq. 4: each wheel's distance error has variance ``k**2 |d|``."""

    k_left: float = 0.0
    k_right: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "k_left", as_nonnegative_scalar(self.k_left, "k_left"))
        object.__setattr__(self, "k_right", as_nonnegative_scalar(self.k_right, "k_right"))

    def densities(self, traj: Trajectory) -> Densities:
        if traj.d_left is None or traj.d_right is None or traj.wheel_base is None:
            raise OdokitInputError("WheelRandomWalk needs a trajectory built from wheels")
        return wheel_densities(
            traj.d_left, traj.d_right, self.k_left, self.k_right, traj.wheel_base
        )

    def scaled(self, f: float) -> WheelRandomWalk:
        return WheelRandomWalk(self.k_left * math.sqrt(f), self.k_right * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"k_left": self.k_left, "k_right": self.k_right}


@dataclass(frozen=True)
class EncoderNoise(_Source):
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
class GyroNoise(_Source):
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
class CorrelatedEncoderGyro(_Source):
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
class InputDensity(_Source):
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
        j_ds, j_dth = arc_input_jacobians(traj.poses[:-1, 2], traj.ds, traj.dtheta)
        b = traj.wheel_base
        return np.stack((0.5 * j_ds - j_dth / b, 0.5 * j_ds + j_dth / b), axis=-1)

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
        moved = w[:-1].copy()
        moved[:, 0, :] -= d[:, 1, None] * w[:-1, 2, :]
        moved[:, 1, :] += d[:, 0, None] * w[:-1, 2, :]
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


@dataclass(frozen=True)
class ErrorModel:
    """A sum of independent error sources; build with ``+``.

    >>> m = WheelRandomWalk(0.003, 0.002) + GyroNoise(1e-6)
    >>> [type(s).__name__ for s in m.sources]
    ['WheelRandomWalk', 'GyroNoise']
    """

    sources: tuple[ErrorSource, ...] = ()

    def __add__(self, other: ErrorSource | ErrorModel) -> ErrorModel:
        extra = other.sources if isinstance(other, ErrorModel) else (other,)
        return ErrorModel(self.sources + tuple(extra))

    def scaled(self, f: float) -> ErrorModel:
        """All variances multiplied by ``f``."""
        return ErrorModel(tuple(s.scaled(f) for s in self.sources))

    def parameters(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for s in self.sources:
            out.update(s.parameters())
        return out


def _as_model(model: ErrorSource | ErrorModel) -> ErrorModel:
    return model if isinstance(model, ErrorModel) else ErrorModel((model,))

"""The error model: independent error sources that add, Chong & Kleeman's wheel noise first.

Every source gives, per sample of a :class:`~odokit.core.kelly.Trajectory`, the world-frame
covariance it adds (six components ``xx, xy, xt, yy, yt, tt``, shape (6, N)); Kelly's engine
(:func:`odokit.core.kelly.propagate`) carries them to every pose. A
:class:`DensitySource` gives the variances of its (distance, heading) input errors over each
sample, spread uniformly along the arc; the integral of Kelly eq. 9 over the arc is then
exact. :class:`WheelNoise` (Chong & Kleeman eq. 4) is the model every robot file, the
command line, the online estimator and the filter use; :class:`ErrorModel` is a sum of
sources, built with ``+``. Units: m, rad, s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from odokit.core import _sym
from odokit.core.checks import FloatArray, as_noise_constant, as_wheel_model
from odokit.core.chong_kleeman import input_covariance_body, wheel_densities, wheel_variances
from odokit.core.drives.base import Drive, DriveNoise
from odokit.core.robot import DiffDrive
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

__all__ = [
    "DensitySource",
    "ErrorModel",
    "ErrorSource",
    "RobotNoise",
    "SlipNoise",
    "WheelNoise",
    "as_error_model",
    "robot_noise",
    "wheel_model",
]

Densities = tuple[FloatArray, FloatArray, FloatArray]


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


class DensitySource:
    """A source given by its input-error variances over each sample (:meth:`densities`)."""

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
class WheelNoise(DensitySource, DriveNoise):
    """Random wheel-distance error with variance proportional to distance (Chong & Kleeman
    eq. 4): a wheel that travels ``d`` metres has a distance error of variance
    ``k**2 * |d|``, independent between wheels and between samples.

    Parameters
    ----------
    k_left, k_right : float
        Noise constants, m^(1/2) (>= 0).

    Examples
    --------
    >>> WheelNoise(0.003, 0.002).variances(3.0, 1.0)
    (2.7e-05, 4e-06)
    >>> m = WheelNoise(0.003, 0.002) + WheelNoise(0.001, 0.0)
    >>> len(m.sources)
    2
    """

    k_left: float = 0.0
    k_right: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "k_left", as_noise_constant(self.k_left, "k_left"))
        object.__setattr__(self, "k_right", as_noise_constant(self.k_right, "k_right"))

    def variances(self, d_left: ArrayLike, d_right: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Variances of the two wheels' distance errors over moves ``d_left, d_right`` (eq. 4).

        Scalars in, floats out; arrays in, arrays out.
        """
        ql, qr = wheel_variances(d_left, d_right, self.k_left, self.k_right)
        if np.ndim(ql) == 0:
            return float(ql), float(qr)  # type: ignore[return-value]
        return ql, qr

    def densities(self, traj: Trajectory) -> Densities:
        if traj.d_left is None or traj.d_right is None or traj.wheel_base is None:
            raise OdokitInputError("WheelNoise needs a trajectory built from wheels")
        return wheel_densities(
            traj.d_left, traj.d_right, self.k_left, self.k_right, traj.wheel_base
        )

    def reading_cov(self, drive: Drive, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """Eq. 4 on a :class:`DiffDrive`'s wheel angles: variance ``k**2 |d| / (D / 2)**2``
        of each wheel's angle over a sample that moves it by ``d = D phi / 2``."""
        if not isinstance(drive, DiffDrive):
            raise OdokitInputError(
                "WheelNoise is the noise of a differential drive's wheels, got a "
                f"{drive.kind} drive"
            )
        hl, hr = 0.5 * drive.left_diameter, 0.5 * drive.right_diameter
        ql, qr = wheel_variances(
            hl * readings[..., 0], hr * readings[..., 1], self.k_left, self.k_right
        )
        out = np.zeros((*readings.shape[:-1], 2, 2))
        out[..., 0, 0] = ql / (hl * hl)
        out[..., 1, 1] = qr / (hr * hr)
        return out

    def scaled(self, f: float) -> WheelNoise:
        return WheelNoise(self.k_left * math.sqrt(f), self.k_right * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"k_left": self.k_left, "k_right": self.k_right}


@dataclass(frozen=True)
class SlipNoise(DensitySource, DriveNoise):
    """Random input errors beyond eq. 4 that real robots show: distance noise per metre and
    distance and heading noise per radian turned (tyre scrub and slip while turning).

    Over a sample that moves ``ds`` along the arc and turns ``dtheta``, the distance input
    error has variance ``along**2 |ds| + turn_along**2 |dtheta|`` and the heading input error
    ``turn_heading**2 |dtheta|``, independent of each other, of the wheel noise and between
    samples, spread uniformly along the arc (a :class:`DensitySource`). On a spot turn the
    wheel noise of eq. 4 gives heading variance ``(k_L**2 + k_R**2) |dtheta| / (2 B)`` and no
    net distance error; ``turn_along`` and ``turn_heading`` free those two from eq. 4's shape.

    Parameters
    ----------
    along : float
        Distance noise per metre travelled, m^(1/2) (variance m^2 per m).
    turn_along : float
        Distance noise per radian turned, m rad^(-1/2) (variance m^2 per rad).
    turn_heading : float
        Heading noise per radian turned, rad^(1/2) (variance rad^2 per rad).

    Examples
    --------
    >>> SlipNoise(turn_heading=0.01).parameters()["turn_heading"]
    0.01
    """

    along: float = 0.0
    turn_along: float = 0.0
    turn_heading: float = 0.0

    def __post_init__(self) -> None:
        for name in ("along", "turn_along", "turn_heading"):
            object.__setattr__(self, name, as_noise_constant(getattr(self, name), name))

    def input_variances(self, ds: ArrayLike, dtheta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Variances ``(q_ss, q_tt)`` of the distance and heading input errors of arcs."""
        ads, adt = np.abs(ds), np.abs(dtheta)
        return (
            self.along**2 * ads + self.turn_along**2 * adt,
            self.turn_heading**2 * adt,
        )

    def densities(self, traj: Trajectory) -> Densities:
        q_ss, q_tt = self.input_variances(traj.ds, traj.dtheta)
        return q_ss, np.zeros_like(traj.ds), q_tt

    def reading_cov(self, drive: Drive, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """None of the readings' own: slip is a motion error (:meth:`motion_cov`)."""
        w = len(drive.readings)
        return np.zeros((*readings.shape[:-1], w, w))

    def motion_cov(self, drive: Drive, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """``diag(q_ss, 0, q_tt)`` of each sample's motion (:meth:`input_variances`)."""
        u = drive.motion(readings, dt)
        q_ss, q_tt = self.input_variances(u[..., 0], u[..., 2])
        out = np.zeros((*readings.shape[:-1], 3, 3))
        out[..., 0, 0] = q_ss
        out[..., 2, 2] = q_tt
        return out

    def scaled(self, f: float) -> SlipNoise:
        r = math.sqrt(f)
        return SlipNoise(self.along * r, self.turn_along * r, self.turn_heading * r)

    def parameters(self) -> dict[str, float]:
        return {
            "along": self.along,
            "turn_along": self.turn_along,
            "turn_heading": self.turn_heading,
        }

    def __bool__(self) -> bool:
        return bool(self.along or self.turn_along or self.turn_heading)


@dataclass(frozen=True)
class ErrorModel(DriveNoise):
    """A sum of independent error sources; build with ``+``.

    Examples
    --------
    >>> from odokit.core.kelly import GyroNoise
    >>> m = WheelNoise(0.003, 0.002) + GyroNoise(1e-6)
    >>> [type(s).__name__ for s in m.sources]
    ['WheelNoise', 'GyroNoise']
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

    def _drive_sources(self) -> list[DriveNoise]:
        bad = [type(s).__name__ for s in self.sources if not isinstance(s, DriveNoise)]
        if bad:
            raise OdokitInputError(
                f"Expected every source to be a drive's noise (a DriveNoise), got {bad[0]}"
            )
        return list(self.sources)  # type: ignore[arg-type]

    def reading_cov(self, drive: Drive, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """The sources' reading covariances, summed (independent sources add)."""
        w = len(drive.readings)
        out = np.zeros((*readings.shape[:-1], w, w))
        for s in self._drive_sources():
            out += s.reading_cov(drive, readings, dt)
        return out

    def motion_cov(
        self, drive: Drive, readings: FloatArray, dt: FloatArray | None
    ) -> FloatArray | None:
        """The sources' motion covariances, summed; None if none has one."""
        parts = [
            q for s in self._drive_sources() if (q := s.motion_cov(drive, readings, dt)) is not None
        ]
        return sum(parts[1:], parts[0]) if parts else None

    def correlated_cov(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        poses: FloatArray,
        *,
        turn_column: FloatArray | None = None,
    ) -> FloatArray | None:
        """The sources' correlated-error pose covariances, summed; None if none has one."""
        parts = [
            c
            for s in self._drive_sources()
            if (c := s.correlated_cov(drive, readings, dt, poses, turn_column=turn_column))
            is not None
        ]
        return sum(parts[1:], parts[0]) if parts else None

    def draw_correlated(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        rng: np.random.Generator,
        runs: int,
    ) -> FloatArray | None:
        """The sources' correlated reading-error draws, summed; None if none has any."""
        parts = [
            e
            for s in self._drive_sources()
            if (e := s.draw_correlated(drive, readings, dt, rng, runs)) is not None
        ]
        return sum(parts[1:], parts[0]) if parts else None

    def correlated_window_cov(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        poses: FloatArray,
        bounds: np.ndarray,
    ) -> tuple[FloatArray, FloatArray] | None:
        """The sources' correlated-error window covariances, summed; None if none has any."""
        parts = [
            w
            for s in self._drive_sources()
            if (w := s.correlated_window_cov(drive, readings, dt, poses, bounds)) is not None
        ]
        if not parts:
            return None
        own, cross = parts[0]
        for o, x in parts[1:]:
            own, cross = own + o, cross + x
        return own, cross


def as_error_model(model: ErrorSource | ErrorModel) -> ErrorModel:
    """``model`` as an :class:`ErrorModel` (a single source becomes a model of one)."""
    return model if isinstance(model, ErrorModel) else ErrorModel((model,))


# a robot's error model as the functions that take one accept it (None: no noise)
RobotNoise = WheelNoise | SlipNoise | ErrorModel | None


def robot_noise(
    noise: WheelNoise | SlipNoise | ErrorModel | None,
) -> tuple[WheelNoise, SlipNoise]:
    """A robot's noise as ``(WheelNoise, SlipNoise)``, the form every engine reads.

    ``noise`` is a :class:`WheelNoise`, a :class:`SlipNoise`, a sum of at most one of each
    (``WheelNoise(...) + SlipNoise(...)``, what :func:`odokit.io.robot_file.read_robot`
    returns) or None (no noise). Other sources need Kelly's engine
    (:func:`odokit.core.kelly.propagate`) and are refused here.
    """
    if noise is None:
        return WheelNoise(), SlipNoise()
    sources = as_error_model(noise).sources
    wheels = [s for s in sources if isinstance(s, WheelNoise)]
    slips = [s for s in sources if isinstance(s, SlipNoise)]
    others = [type(s).__name__ for s in sources if not isinstance(s, WheelNoise | SlipNoise)]
    if others or len(wheels) > 1 or len(slips) > 1:
        raise OdokitInputError(
            "Expected `noise` to be a WheelNoise, a SlipNoise or their sum (at most one "
            f"of each), got {', '.join(type(s).__name__ for s in sources)}; other sources "
            "need odokit.core.kelly.propagate"
        )
    return (wheels[0] if wheels else WheelNoise()), (slips[0] if slips else SlipNoise())


def wheel_model(
    wheel_base: float | DiffDrive,
    k_left: ArrayLike = 0.0,
    k_right: ArrayLike = 0.0,
    noise: WheelNoise | None = None,
) -> tuple[float, float, float]:
    """``(wheel_base, k_left, k_right)`` checked, from loose numbers or from objects.

    The one place the functions that take a wheel model (:func:`odokit.dead_reckon`,
    :func:`odokit.simulate`, :func:`odokit.exact_moments`, ...) read it: ``wheel_base`` is
    a number in m or a :class:`~odokit.core.robot.DiffDrive`; the noise is given either as
    ``k_left, k_right`` (m^(1/2), Chong & Kleeman eq. 4, the papers' form) or as ``noise``,
    not both.
    """
    b = wheel_base.wheel_base if isinstance(wheel_base, DiffDrive) else wheel_base
    if noise is not None:
        if not isinstance(noise, WheelNoise):
            raise OdokitInputError(
                f"Expected `noise` to be a WheelNoise, got {type(noise).__name__}"
            )
        if np.any(np.asarray(k_left) != 0.0) or np.any(np.asarray(k_right) != 0.0):
            raise OdokitInputError("Give the wheel noise as `noise` or as `k_left, k_right`")
        k_left, k_right = noise.k_left, noise.k_right
    return as_wheel_model(b, k_left, k_right)

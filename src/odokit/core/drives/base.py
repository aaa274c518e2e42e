"""A drive: how a vehicle's readings become body-frame motion, and the exact step.

Conventions (every drive, :mod:`odokit.core.drives`)
----------------------------------------------------
* A drive's **readings** are, per sample, what its sensors report for that sample, in SI
  units: wheel rotation angles (rad, positive forward), steering angles (rad, positive to
  the left), gyro yaw increments (rad). A log of ``N`` samples is an array of shape
  ``(N, R)``, samples leading, the ``R`` channels (``Drive.readings``) trailing.
  Rotation channels are increments over the sample; a channel named in
  ``Drive.level_readings`` (a steering angle) is its value during the sample.
* Its **motion** is, per sample, the body-frame displacement ``u = (forward, lateral,
  turn)`` (m, m, rad) of the reference point (odokit's pose: the axle centre of a
  differential drive, the rear-axle centre of a car-like one, the centre of a mecanum
  base), the vehicle moving with a constant body twist during the sample. A two-wheel
  differential drive has ``lateral = 0``; a skid-steer with its body's centre of rotation
  off the axle and a mecanum base do not.
* Its **parameters** (``Drive.parameters``) are the systematic constants a calibration may
  fit (wheel diameters, wheel base, steering offset, gyro bias, ...); the drive gives the
  Jacobian of the motion with respect to its readings and to its parameters.
* Its noise (:class:`DriveNoise`) gives the covariance of each sample's reading errors,
  white between samples, and optionally a covariance of motion errors beyond them (slip).

The exact step (B1)
-------------------
With ``h = turn / 2``, ``phi = theta0 + h`` and ``sinc(h) = sin h / h``, the pose after a
sample of constant body twist is the SE(2) exponential applied to the pose before it::

    x1 = x0 + sinc(h) (cos phi forward - sin phi lateral)                            (B1)
    y1 = y0 + sinc(h) (sin phi forward + cos phi lateral)
    theta1 = theta0 + turn

(``exp`` of the twist ``(v, w, omega)`` over one sample has translation
``V(omega) (v, w)`` with ``V = sinc(omega / 2) R(omega / 2)``.) With ``lateral = 0`` it is
the constant-curvature arc of :mod:`odokit.core.kinematics`, exact on straight lines,
turns on the spot and zero motion alike.

Its Jacobian with respect to the motion (B2), world frame, with ``S = sinc(h)``,
``S' = dsinc(h)``, ``c, s = cos phi, sin phi``, ``a = c forward - s lateral``,
``b = s forward + c lateral``::

    d(x1, y1, theta1) / d forward = (S c, S s, 0)                                    (B2)
    d(x1, y1, theta1) / d lateral = (-S s, S c, 0)
    d(x1, y1, theta1) / d turn    = ((S' a - S b) / 2, (S' b + S a) / 2, 1)

and with respect to the pose before it the transition matrix
``T(p1 - p0) = [[1, 0, -(y1 - y0)], [0, 1, x1 - x0], [0, 0, 1]]`` (Kelly's ``Phi``), as
for the arcs. Both are checked against finite differences in
``tests/core/test_drives.py``.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from typing import ClassVar, Self

import numpy as np
from numpy.typing import ArrayLike

from odokit.core._special import dsinc, sinc
from odokit.core.checks import FloatArray, as_finite, as_pose, overflow_guard
from odokit.errors import OdokitInputError

__all__ = [
    "MOTION",
    "Drive",
    "DriveNoise",
    "as_durations",
    "as_readings",
    "integrate_motion",
    "step_jacobian",
    "step_jacobian_entries",
    "step_turn_column",
]

MOTION = ("forward", "lateral", "turn")
"""The components of a sample's body-frame motion: m, m, rad."""


class Drive(ABC):
    """A vehicle's kinematics: readings to body-frame motion, with Jacobians.

    Subclasses are frozen dataclasses whose fields include the names in
    :attr:`parameters`; every method takes readings of shape ``(..., R)`` and durations
    ``dt`` broadcastable to ``readings.shape[:-1]`` (or None when the drive needs none:
    :attr:`needs_durations`), and returns arrays with the same leading shape.
    """

    kind: ClassVar[str]
    """The robot file's ``[drive] type``."""
    readings: ClassVar[tuple[str, ...]]
    """Names of the reading channels, in order (their units in the drive's docstring)."""
    parameters: ClassVar[tuple[str, ...]]
    """Names of the systematic parameters (dataclass fields), in order."""
    needs_durations: ClassVar[bool] = False
    """Whether :meth:`motion` needs the samples' durations (a gyro's bias does)."""
    level_readings: ClassVar[tuple[str, ...]] = ()
    """The channels that are levels held during the sample (a steering angle: its value
    over the sample), not increments over it (a wheel's rotation, a gyro's yaw increment).
    A log of cumulative readings is differenced on the other channels only."""

    @abstractmethod
    def motion(self, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """Body-frame motion ``(forward, lateral, turn)`` of each sample, shape (..., 3)."""

    @abstractmethod
    def motion_jacobian(self, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """``d motion / d readings``, shape (..., 3, R)."""

    @abstractmethod
    def parameter_jacobian(self, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """``d motion / d parameters``, shape (..., 3, P), P = ``len(parameters)``."""

    @classmethod
    def example(cls) -> Self:
        """A representative drive of this kind (the example data's and simulations'): by
        default the dataclass's defaults; a drive whose fields have none overrides it."""
        try:
            return cls()
        except TypeError:
            raise OdokitInputError(f"A {cls.kind} drive has no example geometry") from None

    def example_readings(
        self, seed: int, samples: int = 2000, rate: float = 50.0
    ) -> tuple[FloatArray, FloatArray]:
        """Readings (N, R) and durations (N,) of a representative path that excites every
        parameter (straights, turns both ways; steering both ways), seeded: the
        simulations, the example data and the calibration's coverage studies use it."""
        raise OdokitInputError(f"A {self.kind} drive has no example path")

    def parameter_values(self) -> FloatArray:
        """The parameters' values, in the order of :attr:`parameters`."""
        return np.array([float(getattr(self, name)) for name in self.parameters])

    def with_parameters(self, **values: float) -> Self:
        """A copy with some parameters replaced (for calibration results)."""
        unknown = sorted(set(values) - set(self.parameters))
        if unknown:
            raise OdokitInputError(
                f"Expected parameters of a {self.kind} drive ({', '.join(self.parameters)}), "
                f"got {', '.join(unknown)}"
            )
        return dataclasses.replace(self, **values)  # type: ignore[type-var]


class DriveNoise(ABC):
    """A drive's random errors: reading errors white between samples, and slip."""

    @classmethod
    def example(cls) -> Self:
        """Representative noise constants (the example data's and simulations'): by default
        the dataclass's defaults; a noise whose defaults are zero should override it."""
        try:
            return cls()
        except TypeError:
            raise OdokitInputError(f"{cls.__name__} has no example constants") from None

    @abstractmethod
    def reading_cov(self, drive: Drive, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """Covariance of each sample's reading errors, shape (..., R, R)."""

    def motion_cov(
        self, drive: Drive, readings: FloatArray, dt: FloatArray | None
    ) -> FloatArray | None:
        """Covariance of each sample's motion errors beyond the readings' (slip),
        body frame, shape (..., 3, 3); None when there is none."""
        return None

    def motion_covariance(
        self, drive: Drive, readings: FloatArray, dt: FloatArray | None
    ) -> FloatArray:
        """Body-frame covariance of each sample's whole motion error, ``J R J^T + Q``
        (eq. P1 of :mod:`odokit.core.drives.propagation`), shape (N, 3, 3). A noise with
        a closed form may override it for speed; it must give the same values."""
        j = drive.motion_jacobian(readings, dt)
        r = self.reading_cov(drive, readings, dt)
        m: FloatArray = np.einsum("nia,nab,njb->nij", j, r, j, optimize=True)
        q = self.motion_cov(drive, readings, dt)
        return m if q is None else m + q

    def correlated_cov(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        poses: FloatArray,
        *,
        turn_column: FloatArray | None = None,
    ) -> FloatArray | None:
        """First-order pose covariance (N + 1, 3, 3) of reading errors correlated between
        samples (a gyro's drifting bias, a compass's level error), added to eq. P2's;
        ``poses`` (N + 1, 3) are the nominal poses, ``turn_column`` (N, 3) the step
        Jacobians' ``d pose_k / d turn_k`` there (B2) when the caller has them
        (:func:`~odokit.core.drives.propagate` does; else :func:`step_turn_column`).
        None when there are none. An override accepts ``turn_column``."""
        return None

    def draw_correlated(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        rng: np.random.Generator,
        runs: int,
    ) -> FloatArray | None:
        """Draws of those correlated reading errors for the Monte Carlo, (runs, N, R);
        None when there are none (and then ``rng`` is not used)."""
        return None

    def correlated_window_cov(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        poses: FloatArray,
        bounds: np.ndarray,
    ) -> tuple[FloatArray, FloatArray] | None:
        """First-order covariance, from those correlated reading errors, of the relative
        poses over the windows ``(bounds[i], bounds[i + 1]]`` (sample indices, each pose
        in the frame of its window's start; ``poses`` as for :meth:`correlated_cov`): each
        window's (W, 3, 3) and each with the next (W - 1, 3, 3), for errors that correlate
        neighbouring windows only (a compass's level error). None when there are none or
        the noise does not give them (a calibration then weights the windows by eq. P2,
        :mod:`odokit.calibration.drive_fit`)."""
        return None


def as_readings(drive: Drive, readings: ArrayLike, name: str = "readings") -> FloatArray:
    """``readings`` checked as a log of shape (N, R) for ``drive``: finite, R its channels."""
    r = as_finite(readings, name)
    width = len(drive.readings)
    if r.ndim != 2 or r.shape[1] != width:
        raise OdokitInputError(
            f"Expected `{name}` to have shape (N, {width}) for a {drive.kind} drive "
            f"(columns {', '.join(drive.readings)}), got {r.shape}"
        )
    return r


def as_durations(drive: Drive, dt: ArrayLike | None, n: int, name: str = "dt") -> FloatArray | None:
    """The samples' durations (s, > 0, finite, shape (N,)); required if the drive needs them."""
    if dt is None:
        if drive.needs_durations:
            raise OdokitInputError(
                f"Expected `{name}` (the samples' durations, s): a {drive.kind} drive needs them"
            )
        return None
    d = np.broadcast_to(as_finite(dt, name), (n,)).astype(float)
    if np.any(d <= 0.0):
        bad = int(np.flatnonzero(d <= 0.0)[0])
        raise OdokitInputError(f"Expected `{name}` > 0 everywhere, got {d[bad]!r} at sample {bad}")
    return d


def integrate_motion(motion: FloatArray, pose0: ArrayLike = (0.0, 0.0, 0.0)) -> FloatArray:
    """Poses before the first and after every sample of ``motion`` (..., N, 3), by eq. B1.

    Returns shape (..., N + 1, 3); ``theta`` accumulated, not wrapped.
    """
    p0 = as_pose(pose0)
    u = np.asarray(motion, dtype=float)
    lead = u.shape[:-2]
    n = u.shape[-2]
    out = np.empty((*lead, n + 1, 3))
    out[..., 0, :] = p0
    with overflow_guard():
        theta = p0[2] + np.cumsum(u[..., 2], axis=-1)
        h = 0.5 * u[..., 2]
        phi = theta - h
        sh = sinc(h)
        c, s = np.cos(phi), np.sin(phi)
        out[..., 1:, 0] = p0[0] + np.cumsum(sh * (c * u[..., 0] - s * u[..., 1]), axis=-1)
        out[..., 1:, 1] = p0[1] + np.cumsum(sh * (s * u[..., 0] + c * u[..., 1]), axis=-1)
        out[..., 1:, 2] = theta
    return out


def step_jacobian_entries(
    heading0: FloatArray, motion: FloatArray
) -> list[list[FloatArray | None]]:
    """The entries of eq. B2 as arrays of the samples' shape (rows x, y, theta; columns
    forward, lateral, turn), None for the structural zeros of the last row (whose turn
    entry is 1)."""
    f, lat, turn = motion[..., 0], motion[..., 1], motion[..., 2]
    h = 0.5 * turn
    sh, dsh = sinc(h), dsinc(h)
    phi = heading0 + h
    c, s = np.cos(phi), np.sin(phi)
    a = c * f - s * lat
    b = s * f + c * lat
    shc, shs = sh * c, sh * s
    tx, ty = 0.5 * (dsh * a - sh * b), 0.5 * (dsh * b + sh * a)
    return [[shc, -shs, tx], [shs, shc, ty], [None, None, np.ones_like(tx)]]


def step_jacobian(heading0: FloatArray, motion: FloatArray) -> FloatArray:
    """World-frame ``d pose1 / d motion`` of samples starting at ``heading0`` (eq. B2),
    shape (..., 3, 3)."""
    e = step_jacobian_entries(heading0, motion)
    out = np.zeros((*np.shape(e[2][2]), 3, 3))  # type: ignore[arg-type]
    for i, row in enumerate(e):
        for j, v in enumerate(row):
            if v is not None:
                out[..., i, j] = v
    return out


def step_turn_column(heading0: FloatArray, motion: FloatArray) -> FloatArray:
    """``d pose1 / d turn`` alone, the last column of eq. B2, shape (..., 3)."""
    e = step_jacobian_entries(heading0, motion)
    return np.stack((e[0][2], e[1][2], e[2][2]), axis=-1)  # type: ignore[arg-type]

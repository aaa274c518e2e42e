"""Wheels plus a compass: Kelly's direct heading (section 3.1) as a drive.

Why a drive whose readings are the compass's increments
-------------------------------------------------------
A compass reads the heading itself, a level. A drive's motion is per sample and
body-frame, composed by the exact step (B1); the turn of sample ``k`` is then the
difference of two compass readings, ``psi_k - psi_{k-1}``, which one sample's readings
cannot give if the channel were the level. So the channel is the compass heading's
**increment** over the sample, ``heading_increment`` (rad), what differencing a compass
log gives (a log of cumulative readings is differenced on every channel but the level
ones: the compass column is treated like a gyro's integrated yaw). What makes the heading
direct is not the kinematics but the errors: each compass *reading* has a white error, so
the increments' errors are differences of neighbours, correlated between samples. That
lives in the noise (:class:`CompassNoise`), through the ``correlated_cov`` hook:

1. Motion: ``forward = (D_L phi_L + D_R phi_R) / 4``, ``lateral = 0``,
   ``turn = wrap(heading_increment)`` (wrapped to (-pi, pi], so a raw compass log's
   jump at +-pi is one small turn); ``d turn / d heading_increment = 1``.          (H1)
2. The compass's reading ``k`` (the heading after sample ``k``) has error ``e_k``,
   variance ``sigma_c^2``, white between readings; reading 0 is ``pose0``'s heading, its
   error (a persisting offset: declination, hard iron) is ``cov0``'s. The increment
   errors are ``e_k - e_{k-1}`` (``e_0 = 0``).                                     (H2)
3. Summed by parts (:mod:`~odokit.core.drives.correlated`, eqs. C6-C7) the pose error is
   ``sum_{k<n} D_k e_k + l_n e_n``, ``D_k = T(p_{k+1} - p_k) l_k - l_{k+1}`` with no
   heading component: heading errors do not accumulate into the position (Kelly's
   ``Phi = I``); the heading's variance is ``sigma_c^2`` at every sample.          (H3)
4. On a straight line of samples ``d`` long, ``D_k = (0, d, 0)`` and ``l_n = (0, d/2, 1)``
   (the chord's middle), so the cross-track variance after ``n`` samples is
   ``((n - 1) + 1/4) d^2 sigma_c^2``: Kelly's eq. 13, ``|V| sigma_tt s`` with the density
   ``sigma_tt = sigma_c^2 dt``, less ``3/4 d^2 sigma_c^2``, which vanishes relative to it
   as the samples shrink (``tests/core/test_drive_gyro.py``, against
   :func:`odokit.core.kelly.propagate_direct`).                                     (H4)
5. Wheel noise as for the gyro (eq. G3 of :mod:`~odokit.core.drives.gyro`): along-track
   only, ``(k_L^2 |d_L| + k_R^2 |d_R|) / 4`` per sample.                           (H5)
6. Over a calibration's windows (relative poses between ground-truth samples) the
   heading's error is ``e_b - e_a``, variance ``2 sigma_c^2``, and neighbouring windows
   share the reading at their common boundary: eqs. C8-C9 of
   :mod:`~odokit.core.drives.correlated`, through the ``correlated_window_cov`` hook. (H6)

Real compass errors are not all white: a heading-dependent deviation (soft iron) and
local magnetic fields are correlated along the path; only the white part and a constant
offset (``cov0``) are modelled.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from odokit.core.checks import FloatArray, as_noise_constant, as_positive_scalar
from odokit.core.drives.base import Drive, DriveNoise, step_turn_column
from odokit.core.drives.correlated import (
    draw_level_errors,
    level_error_cov,
    level_window_cov,
)
from odokit.core.drives.gyro import example_motion
from odokit.core.error_model import ErrorModel
from odokit.core.stats import wrap_angle
from odokit.errors import OdokitInputError

__all__ = ["CompassNoise", "WheelsCompass"]


@dataclass(frozen=True)
class WheelsCompass(Drive):
    """Forward motion from two wheels' angles, heading from a compass (eq. H1).

    Parameters
    ----------
    wheel_base : float
        Distance between the wheels, m (> 0); only for the example path.
    left_diameter, right_diameter : float
        Effective wheel diameters, m (> 0).

    Examples
    --------
    >>> c = WheelsCompass(0.2, 0.084, 0.084)
    >>> c.motion(np.array([[10.0, 10.0, 2 * np.pi - 0.1]]), None).round(4).tolist()
    [[0.42, 0.0, -0.1]]
    """

    wheel_base: float
    left_diameter: float
    right_diameter: float

    kind: ClassVar[str] = "wheels-compass"
    readings: ClassVar[tuple[str, ...]] = ("left_angle", "right_angle", "heading_increment")
    parameters: ClassVar[tuple[str, ...]] = ("left_diameter", "right_diameter")

    @classmethod
    def example(cls) -> WheelsCompass:
        """The example data's and simulations' model: a small robot with a compass."""
        return cls(0.2, 0.084, 0.085)

    def __post_init__(self) -> None:
        for name in ("wheel_base", "left_diameter", "right_diameter"):
            object.__setattr__(self, name, as_positive_scalar(getattr(self, name), name))

    def motion(self, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        out = np.zeros((*readings.shape[:-1], 3))
        out[..., 0] = 0.25 * (self.left_diameter * readings[..., 0])
        out[..., 0] += 0.25 * (self.right_diameter * readings[..., 1])  # (H1)
        out[..., 2] = wrap_angle(readings[..., 2])
        return out

    def motion_jacobian(self, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        jac = np.zeros((3, 3))
        jac[0, 0], jac[0, 1], jac[2, 2] = 0.25 * self.left_diameter, 0.25 * self.right_diameter, 1
        return np.broadcast_to(jac, (*readings.shape[:-1], 3, 3)).copy()

    def parameter_jacobian(self, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        out = np.zeros((*readings.shape[:-1], 3, 2))
        out[..., 0, 0] = 0.25 * readings[..., 0]
        out[..., 0, 1] = 0.25 * readings[..., 1]
        return out

    def example_readings(
        self, seed: int, samples: int = 2000, rate: float = 50.0
    ) -> tuple[FloatArray, FloatArray]:
        """The path of :func:`~odokit.core.drives.gyro.example_motion`, as this drive reads
        it (heading increments wrapped as a compass's differenced log would be)."""
        ds, dtheta, dt = example_motion(seed, samples, rate)
        half = 0.5 * self.wheel_base * dtheta
        return np.column_stack(
            (
                2.0 * (ds - half) / self.left_diameter,
                2.0 * (ds + half) / self.right_diameter,
                wrap_angle(dtheta),
            )
        ), dt


@dataclass(frozen=True)
class CompassNoise(DriveNoise):
    """Random errors of a :class:`WheelsCompass`: wheel noise (H5) and the compass
    readings' white error (H2-H3).

    Parameters
    ----------
    k_left, k_right : float
        Chong & Kleeman's wheel noise constants, m^(1/2) (>= 0).
    compass_sd : float
        Standard deviation of one compass reading's error, rad (>= 0); Kelly's density
        is ``compass_sd**2 * dt``.
    """

    k_left: float = 0.0
    k_right: float = 0.0
    compass_sd: float = 0.0

    @classmethod
    def example(cls) -> CompassNoise:
        """The example data's and simulations' model: a compass reading within 0.03 rad."""
        return cls(2e-3, 2e-3, 0.03)

    def __post_init__(self) -> None:
        for name in ("k_left", "k_right", "compass_sd"):
            object.__setattr__(self, name, as_noise_constant(getattr(self, name), name))

    def _drive(self, drive: Drive) -> WheelsCompass:
        if not isinstance(drive, WheelsCompass):
            raise OdokitInputError(
                f"CompassNoise is the noise of a wheels-compass drive, got a {drive.kind} drive"
            )
        return drive

    def reading_cov(self, drive: Drive, readings: FloatArray, dt: FloatArray | None) -> FloatArray:
        """Eq. H5 on the wheel angles; the compass's errors are correlated (H2), not here."""
        c = self._drive(drive)
        out = np.zeros((*readings.shape[:-1], 3, 3))
        out[..., 0, 0] = self.k_left**2 * np.abs(readings[..., 0]) / (0.5 * c.left_diameter)
        out[..., 1, 1] = self.k_right**2 * np.abs(readings[..., 1]) / (0.5 * c.right_diameter)
        return out

    def correlated_cov(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        poses: FloatArray,
        *,
        turn_column: FloatArray | None = None,
    ) -> FloatArray | None:
        """Eq. H3 (C6-C7): the compass readings' white errors seen through increments."""
        c = self._drive(drive)
        if not self.compass_sd:
            return None
        ell = turn_column
        if ell is None:
            ell = step_turn_column(poses[:-1, 2], c.motion(readings, dt))
        return level_error_cov(ell, poses, np.full(readings.shape[0], self.compass_sd**2))

    def draw_correlated(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        rng: np.random.Generator,
        runs: int,
    ) -> FloatArray | None:
        """Increment errors ``e_k - e_{k-1}`` of ``runs`` sets of compass errors (H2)."""
        self._drive(drive)
        if not self.compass_sd:
            return None
        out = np.zeros((runs, *readings.shape))
        var = np.full(readings.shape[0], self.compass_sd**2)
        out[..., 2] = draw_level_errors(var, rng, runs)
        return out

    def correlated_window_cov(
        self,
        drive: Drive,
        readings: FloatArray,
        dt: FloatArray | None,
        poses: FloatArray,
        bounds: np.ndarray,
    ) -> tuple[FloatArray, FloatArray] | None:
        """Eq. H6 (C8-C9): the compass errors over windows, neighbours sharing a reading."""
        c = self._drive(drive)
        if not self.compass_sd:
            return None
        ell = step_turn_column(poses[:-1, 2], c.motion(readings, dt))
        var = np.full(readings.shape[0], self.compass_sd**2)
        return level_window_cov(ell, poses, var, bounds)  # (H6)

    def __add__(self, other: DriveNoise) -> ErrorModel:
        return ErrorModel((self,)) + other  # type: ignore[arg-type,operator]

    def scaled(self, f: float) -> CompassNoise:
        """All variances multiplied by ``f``."""
        r = float(np.sqrt(f))
        return CompassNoise(self.k_left * r, self.k_right * r, self.compass_sd * r)

    def parameters(self) -> dict[str, float]:
        return {"k_left": self.k_left, "k_right": self.k_right, "compass_sd": self.compass_sd}

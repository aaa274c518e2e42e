"""Extra Kelly-style error sources and per-run random parameters (section 2).

Part of the prototype indexed by :mod:`model` (its docstring has the derivations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from honesty_clock import F

from odokit.core.kelly import (
    EncoderNoise,
    ErrorModel,
    GyroNoise,
    InputDensity,
    Trajectory,
    WheelNoise,
)


@dataclass(frozen=True)
class TurnSlip:
    """Heading noise per radian turned: variance ``sigma**2 |dtheta|`` per sample.

    Derivation: slip of the wheels' contact patches while turning (largest on the spot,
    where the tyres scrub) adds a white heading input error whose variance grows with the
    angle turned, not with the distance driven. As a Kelly source it is an input density
    ``q_tt = sigma^2 |dtheta|`` (``q_ss = q_st = 0``), so eq. 9 propagates it like any other
    heading noise (its position effect comes through ``Phi``). On a spot turn eq. 4 gives
    ``(k_L^2 + k_R^2) |dtheta| / (2 B)``: the same shape; the two separate on arcs and lines.
    Implemented through odokit's public :class:`InputDensity` (per-time density ``q / dt``).
    """

    sigma: float

    def _density(self, traj: Trajectory) -> InputDensity:
        dt = traj.durations("TurnSlip")
        q = np.zeros((traj.n, 2, 2))
        with np.errstate(divide="ignore", invalid="ignore"):
            q[:, 1, 1] = np.where(dt > 0, self.sigma**2 * np.abs(traj.dtheta) / dt, 0.0)
        return InputDensity(q, per="time")

    def increments(self, traj: Trajectory) -> F:
        return self._density(traj).increments(traj)

    def current(self, traj: Trajectory) -> F | None:
        return None

    def scaled(self, f: float) -> TurnSlip:
        return TurnSlip(self.sigma * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"turn_sigma": self.sigma}


@dataclass(frozen=True)
class TurnDisplacement:
    """Distance noise per radian turned: variance ``sigma**2 |dtheta|`` of the distance input.

    Derivation: a spot turn scrubs the tyres and can displace the axle centre. Kelly's input
    model has a distance and a heading input only, so the displacement is modelled along
    the current heading (``q_ss = sigma^2 |dtheta|``); over a turn the heading sweeps, so
    the position covariance it produces spreads over both axes. Zero on straight lines.
    """

    sigma: float

    def _density(self, traj: Trajectory) -> InputDensity:
        dt = traj.durations("TurnDisplacement")
        q = np.zeros((traj.n, 2, 2))
        with np.errstate(divide="ignore", invalid="ignore"):
            q[:, 0, 0] = np.where(dt > 0, self.sigma**2 * np.abs(traj.dtheta) / dt, 0.0)
        return InputDensity(q, per="time")

    def increments(self, traj: Trajectory) -> F:
        return self._density(traj).increments(traj)

    def current(self, traj: Trajectory) -> F | None:
        return None

    def scaled(self, f: float) -> TurnDisplacement:
        return TurnDisplacement(self.sigma * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"turn_disp_sigma": self.sigma}


def along_track_slip(sigma: float) -> EncoderNoise:
    """Common-mode distance noise, variance ``sigma**2 |ds|`` (both wheels slip together).

    Eq. 4 with ``k_L = k_R = k`` gives distance variance ``k^2 |ds| / 2`` *tied* to heading
    variance ``2 k^2 |ds| / B^2``; this term adds distance variance alone (Kelly's
    encoder random walk ``sigma_vv = alpha |V|`` with ``alpha = sigma^2``).
    """
    return EncoderNoise(sigma**2)


def heading_per_time(sigma: float) -> GyroNoise:
    """Heading noise per second, variance ``sigma**2 dt`` (a speed-dependent term: per
    metre driven its variance is ``sigma^2 / v``, larger when the robot is slow)."""
    return GyroNoise(sigma**2)


@dataclass(frozen=True)
class RandomParameters:
    """A run's own deviation of the relative parameters ``u ~ N(0, diag(sd_d^2, sd_d^2,
    sd_b^2))`` (diameters, wheel base), constant over the run.

    Pose error ``J(t) u`` with ``J`` the sensitivity of odometry to the parameters, so the
    covariance ``J S J^T`` is fully correlated along the run and grows with distance (like
    the uncertainty of calibrated parameters, which enters the same way with ``S`` replaced
    by the estimate's covariance).
    """

    sd_diameter: float
    sd_base: float

    def matrix(self) -> F:
        return np.diag([self.sd_diameter**2, self.sd_diameter**2, self.sd_base**2])


# Variance parameters of the windowed model (each is a standard deviation; variance = s^2).
TERMS: dict[str, tuple[str, ...]] = {
    "W": ("k_left", "k_right"),  # eq. 4
    "S": ("k_sym",),  # eq. 4 with k_left = k_right
    "C": ("cd_pos", "cd_head"),  # constant diagonal growth per second (the ROS-style model)
    "T": ("turn",),  # heading per radian turned
    "D": ("turn_disp",),  # distance per radian turned
    "E": ("along",),  # common-mode distance per metre
    "G": ("per_time",),  # heading per second
    "R": ("re_diameter", "re_base"),  # per-run random parameters
    "N": ("gt_pos", "gt_head"),  # ground-truth noise (nuisance)
}
UNIT_SOURCES = {
    "k_sym": lambda: WheelNoise(1.0, 1.0),
    "k_left": lambda: WheelNoise(1.0, 0.0),
    "k_right": lambda: WheelNoise(0.0, 1.0),
    "turn": lambda: TurnSlip(1.0),
    "turn_disp": lambda: TurnDisplacement(1.0),
    "along": lambda: along_track_slip(1.0),
    "per_time": lambda: heading_per_time(1.0),
}


def error_model(sd: dict[str, float]) -> ErrorModel:
    """The Kelly error model of the input-noise terms in ``sd`` (unknown names ignored)."""
    m = ErrorModel()
    if sd.get("k_sym", 0):
        m = m + WheelNoise(abs(sd["k_sym"]), abs(sd["k_sym"]))
    if sd.get("k_left", 0) or sd.get("k_right", 0):
        m = m + WheelNoise(abs(sd.get("k_left", 0.0)), abs(sd.get("k_right", 0.0)))
    if sd.get("turn", 0):
        m = m + TurnSlip(abs(sd["turn"]))
    if sd.get("turn_disp", 0):
        m = m + TurnDisplacement(abs(sd["turn_disp"]))
    if sd.get("along", 0):
        m = m + along_track_slip(abs(sd["along"]))
    if sd.get("per_time", 0):
        m = m + heading_per_time(abs(sd["per_time"]))
    return m

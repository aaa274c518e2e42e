"""Covariance models of odometry: Chong & Kleeman's wheel-noise model and the classical one."""

from odokit.covariance.chong_kleeman import (
    arc_covariance,
    eq25_printed,
    propagate,
    spot_turn_covariance,
    straight_line_covariance,
)

__all__ = [
    "arc_covariance",
    "eq25_printed",
    "propagate",
    "spot_turn_covariance",
    "straight_line_covariance",
]

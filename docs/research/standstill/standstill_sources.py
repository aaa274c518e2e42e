"""Extra error sources and the joint covariance of errors at several points.

Part of the prototype indexed by :mod:`standstill` (its docstring has the derivations).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from odokit.core.error_model import Densities
from odokit.core.error_model import DensitySource as _Source
from odokit.core.error_model import WheelNoise as WheelRandomWalk
from odokit.core.kelly import EncoderNoise, ErrorSource, Trajectory

F = NDArray[np.floating[Any]]
CHI2_1_95 = 3.841458820694124
CHI2_3_95 = 7.814727903251178


@dataclass(frozen=True)
class TurnSlip(_Source):
    """Heading noise per radian turned: input density ``q_tt = sigma^2 |dtheta|`` per sample
    (tyre scrub while turning; on a spot turn it has eq. 4's shape, on arcs it does not)."""

    sigma: float = 1.0

    def densities(self, traj: Trajectory) -> Densities:
        z = np.zeros_like(traj.ds)
        return z, z, self.sigma**2 * np.abs(traj.dtheta)

    def scaled(self, f: float) -> TurnSlip:
        return TurnSlip(self.sigma * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"sigma": self.sigma}


@dataclass(frozen=True)
class TurnDisplacement(_Source):
    """Distance noise per radian turned: ``q_ss = sigma^2 |dtheta|`` (a spot turn's scrub
    displaces the axle centre; along the heading, which sweeps during the turn). Zero on
    straight lines. Post-hoc candidate (not in the pre-registered list)."""

    sigma: float = 1.0

    def densities(self, traj: Trajectory) -> Densities:
        z = np.zeros_like(traj.ds)
        return self.sigma**2 * np.abs(traj.dtheta), z, z

    def scaled(self, f: float) -> TurnDisplacement:
        return TurnDisplacement(self.sigma * math.sqrt(f))

    def parameters(self) -> dict[str, float]:
        return {"sigma": self.sigma}


def unit_sources() -> dict[str, ErrorSource]:
    """Kelly sources at unit scale, keyed by the name of their standard deviation."""
    return {
        "k_left": WheelRandomWalk(1.0, 0.0),
        "k_right": WheelRandomWalk(0.0, 1.0),
        "turn": TurnSlip(1.0),
        "along": EncoderNoise(1.0),  # distance noise per metre, variance sigma^2 |ds|
        "turn_disp": TurnDisplacement(1.0),
    }


def wrap(a: F | float) -> F:
    """Angle(s) wrapped to (-pi, pi]."""
    out: F = -((-np.asarray(a, dtype=float) + math.pi) % (2 * math.pi) - math.pi)
    return out


def phi(pt: F, ps: F) -> F:
    """Kelly's ``Phi(t, s)`` from the two poses (positions only matter)."""
    return np.array([[1.0, 0.0, -(pt[1] - ps[1])], [0.0, 1.0, pt[0] - ps[0]], [0.0, 0.0, 1.0]])


def joint_from_history(p: F, poses: F) -> F:
    """Joint covariance of errors at K points from their marginal covariances.

    Parameters
    ----------
    p : (K, 3, 3) covariance history at the points (time order)
    poses : (K, 3) odometry poses at the points

    Returns
    -------
    (3K, 3K) matrix with blocks ``P(s) Phi(t, s)^T`` for ``s <= t`` (derivation 1).
    """
    k = p.shape[0]
    out = np.zeros((3 * k, 3 * k))
    for a in range(k):
        out[3 * a : 3 * a + 3, 3 * a : 3 * a + 3] = p[a]
        for b in range(a + 1, k):
            c = p[a] @ phi(poses[b], poses[a]).T
            out[3 * a : 3 * a + 3, 3 * b : 3 * b + 3] = c
            out[3 * b : 3 * b + 3, 3 * a : 3 * a + 3] = c.T
    return 0.5 * (out + out.T)

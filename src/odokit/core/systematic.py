"""Systematic odometry errors by Kelly's transition matrix (Kelly 2002, section 1.1, 2.3).

A systematic error is a deterministic input error; to first order its effect at sample
``k`` is ``sum_{i<=k} Phi(k, i) J_i du_i`` with ``J_i`` the arc Jacobian of sample ``i``
w.r.t. its (distance, turn) inputs and ``du_i`` the input error the parameter causes in it.

Conventions: the *error* is the true pose minus the odometry's, for the same encoder
readings, when the true parameter differs from the one odometry used:

* ``left_scale``, ``right_scale`` (fractions): the wheel truly travels ``(1 + e)`` times
  the distance odometry computes (a wheel diameter or encoder scale error);
* ``wheel_base`` (m): the true wheel base is the nominal plus this;
* ``gyro_bias`` (rad/s): the gyro reads the true rate plus this (for gyro-heading
  odometry; needs sample durations).

Why errors cancel or not: a uniform scale of the robot (both wheels by ``e`` and the
wheel base by ``e B``: a units error) leaves every turn alone and stretches every chord, so
the position error is ``e (p_k - p_0)`` and vanishes on a closed path. A common wheel scale
alone also scales every turn (``2 pi e`` of heading left after a loop), and a wheel-base
error scales every turn the other way (``-2 pi dB / B``): neither cancels. Driving a path
backward flips the sign of every distance, hence of every scale-induced input error,
while a random walk's variance (``k^2 |d|``) does not change sign: systematic errors of
an out-and-back drive cancel, random ones add (see ``examples/systematic_errors.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odokit.core.checks import FloatArray, as_finite, finite_result, named, overflow_guard
from odokit.core.engine import accumulate_covariance
from odokit.core.kinematics import arc_input_jacobians
from odokit.core.trajectory import Trajectory
from odokit.errors import OdokitInputError

__all__ = ["PARAMETERS", "SystematicErrors", "pose_error", "sensitivities"]

PARAMETERS = ("left_scale", "right_scale", "wheel_base", "gyro_bias")


@dataclass(frozen=True)
class SystematicErrors:
    """Parameter errors (see the module docstring for their conventions)."""

    left_scale: float = 0.0
    right_scale: float = 0.0
    wheel_base: float = 0.0
    gyro_bias: float = 0.0

    def __post_init__(self) -> None:
        for name in PARAMETERS:
            object.__setattr__(self, name, float(as_finite(getattr(self, name), name)))


def _input_errors(traj: Trajectory, name: str) -> tuple[FloatArray, FloatArray]:
    """Per-sample (distance, turn) input errors per unit of parameter ``name``."""
    z = np.zeros_like(traj.ds)
    if name == "gyro_bias":
        return z, -traj.durations("gyro_bias")  # true rate = measured - bias
    if traj.d_left is None or traj.d_right is None or traj.wheel_base is None:
        raise OdokitInputError(f"`{name}` needs a trajectory built from wheels")
    b = traj.wheel_base
    if name == "left_scale":
        return 0.5 * traj.d_left, -traj.d_left / b
    if name == "right_scale":
        return 0.5 * traj.d_right, traj.d_right / b
    if name == "wheel_base":
        return z, -traj.dtheta / b  # dtheta = (R - L) / B
    raise OdokitInputError(f"Expected a parameter in {PARAMETERS}, got {name!r}")


def _propagate_vectors(traj: Trajectory, v: FloatArray) -> FloatArray:
    """``sum_{i<=k} Phi(k, i) v_i`` for every k, shape (N + 1, 3).

    ``Phi M Phi^T`` maps the last column of ``M`` as ``Phi`` maps a vector, so the blocked
    covariance sums carry the vectors as that column (accurate far from the origin).
    """
    u = np.zeros((6, traj.n))
    u[2], u[4], u[5] = v[:, 0], v[:, 1], v[:, 2]
    covs = accumulate_covariance(traj.poses, u, np.zeros((3, 3)))
    out: FloatArray = np.ascontiguousarray(covs[:, :, 2])
    return out


def sensitivities(traj: Trajectory, names: tuple[str, ...] | None = None) -> dict[str, FloatArray]:
    """``d pose_k / d parameter`` at every sample, shape (N + 1, 3) per parameter.

    ``names`` defaults to the parameters the trajectory supports (the wheel ones for a
    wheel trajectory, ``gyro_bias`` when it has durations).
    """
    if names is None:
        names = tuple(
            n
            for n in PARAMETERS
            if (n != "gyro_bias" and traj.wheel_base is not None)
            or (n == "gyro_bias" and traj.dt is not None)
        )
    with overflow_guard():
        j_ds, j_dth = arc_input_jacobians(traj.poses[:-1, 2], traj.ds, traj.dtheta)
    out = {}
    for name in names:
        with overflow_guard():
            e_ds, e_dth = _input_errors(traj, name)
            s = _propagate_vectors(traj, j_ds * e_ds[:, None] + j_dth * e_dth[:, None])
        what = f"sensitivity to `{name}`"
        out[name] = finite_result(s, what, named(*_inputs(traj)), _GROWTH)
    return out


_GROWTH = " (sensitivities grow as the distance times the turn, |d|^2 / wheel_base)"


def _inputs(traj: Trajectory) -> tuple[str, ...]:
    """The inputs a trajectory's sensitivities are computed from, for overflow messages."""
    wheels = (
        ("d_left", "d_right", "wheel_base") if traj.wheel_base is not None else ("ds", "dtheta")
    )
    return ("pose0", *wheels) if traj.dt is None else ("pose0", *wheels, "dt")


def pose_error(traj: Trajectory, errors: SystematicErrors) -> FloatArray:
    """First-order pose error (true - odometry) at every sample, shape (N + 1, 3)."""
    used = tuple(n for n in PARAMETERS if getattr(errors, n) != 0.0)
    sens = sensitivities(traj, used)
    out = np.zeros((traj.n + 1, 3))
    with overflow_guard():
        for n in used:
            out += getattr(errors, n) * sens[n]
    return finite_result(out, "pose error", named(*_inputs(traj), *used), _GROWTH)

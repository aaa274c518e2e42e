"""A robot's error model ``WheelNoise + SlipNoise`` as the engines read it.

The functions that take a wheel model (:func:`odokit.dead_reckon`, :func:`odokit.simulate`,
the online estimator and the filter) accept ``noise`` as a
:class:`~odokit.core.error_model.WheelNoise`, a :class:`~odokit.core.error_model.SlipNoise`
or their sum (:func:`~odokit.core.error_model.robot_noise`), or the loose ``k_left,
k_right`` of the papers (then with at most a SlipNoise as ``noise``).
:func:`noise_model` reads it once; :func:`wheel_only` is the same for the functions that
model eq. 4 alone and refuse a nonzero SlipNoise; :func:`body_covariance` is the motion
covariance of arcs under both (Kelly eq. 11 with the two sources' input densities added).
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from odokit.core import _sym
from odokit.core.checks import FloatArray
from odokit.core.chong_kleeman import (
    input_covariance_body,
    motion_covariance_body,
    wheel_densities,
)
from odokit.core.engine import BodyCovariance
from odokit.core.error_model import (
    ErrorModel,
    RobotNoise,
    SlipNoise,
    WheelNoise,
    robot_noise,
    wheel_model,
)
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError

__all__ = ["CARRY_SLIP", "RobotNoise", "body_covariance", "noise_model", "wheel_only"]

# the functions that carry a SlipNoise, for the refusals of those that do not
CARRY_SLIP = (
    "odokit.dead_reckon, odokit.simulate, OdometryEstimator, PoseEKF, run_with_fixes, "
    "LogFilter and odokit.core.kelly.propagate"
)


def noise_model(
    wheel_base: float | DiffDrive,
    k_left: ArrayLike,
    k_right: ArrayLike,
    noise: RobotNoise,
) -> tuple[float, float, float, SlipNoise]:
    """``(wheel_base, k_left, k_right, slip)`` checked (module docstring).

    The wheel part goes through :func:`~odokit.core.error_model.wheel_model` (the one
    place the wheel model is read): a WheelNoise in ``noise`` and nonzero ``k_left,
    k_right`` together are refused there.
    """
    if noise is None or isinstance(noise, WheelNoise):
        return (*wheel_model(wheel_base, k_left, k_right, noise), SlipNoise())
    if not isinstance(noise, SlipNoise | ErrorModel):
        raise OdokitInputError(
            "Expected `noise` to be a WheelNoise, a SlipNoise or their sum, got "
            f"{type(noise).__name__}"
        )
    wheel, slip = robot_noise(noise)
    has_wheel = isinstance(noise, ErrorModel) and any(
        isinstance(s, WheelNoise) for s in noise.sources
    )
    return (*wheel_model(wheel_base, k_left, k_right, wheel if has_wheel else None), slip)


def wheel_only(
    wheel_base: float | DiffDrive,
    k_left: ArrayLike,
    k_right: ArrayLike,
    noise: RobotNoise,
    function: str,
) -> tuple[float, float, float]:
    """As :func:`noise_model` for a ``function`` that models eq. 4 only: a nonzero
    SlipNoise is refused, naming the functions that carry it."""
    b, kl, kr, slip = noise_model(wheel_base, k_left, k_right, noise)
    if slip:
        raise OdokitInputError(
            f"`noise`: {function} models the wheel noise of Chong & Kleeman eq. 4 only and "
            f"cannot carry a nonzero SlipNoise; {CARRY_SLIP} carry it"
        )
    return b, kl, kr


def body_covariance(kl: float, kr: float, b: float, slip: SlipNoise) -> BodyCovariance:
    """``body(ds, dth, d_left, d_right)``: the arcs' motion covariance in their start frames
    (:data:`odokit.core.engine.BodyCovariance`) for wheel noise ``kl, kr`` (eq. 4) plus
    ``slip``; without slip exactly :func:`~odokit.core.chong_kleeman.motion_covariance_body`."""
    if not slip:

        def wheels(ds: FloatArray, dth: FloatArray, le: FloatArray, ri: FloatArray) -> _sym.Sym:
            return motion_covariance_body(ds, dth, le, ri, kl, kr, b)

        return wheels

    def both(ds: FloatArray, dth: FloatArray, le: FloatArray, ri: FloatArray) -> _sym.Sym:
        q_ss, q_st, q_tt = wheel_densities(le, ri, kl, kr, b)  # Chong & Kleeman eq. 4
        s_ss, s_tt = slip.input_variances(ds, dth)  # SlipNoise: along, turn_along, turn_heading
        return input_covariance_body(ds, dth, q_ss + s_ss, q_st, q_tt + s_tt)  # Kelly eq. 11

    return both

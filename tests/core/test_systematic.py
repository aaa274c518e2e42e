"""Systematic errors: against perturbed dead reckoning, cancellation and reversal."""

from __future__ import annotations

import numpy as np
import pytest

from odokit import dead_reckon, integrate
from odokit.core.kelly import Trajectory
from odokit.core.systematic import SystematicErrors, pose_error, sensitivities

B = 0.4
RNG = np.random.default_rng(3)
DL = 0.05 + 0.03 * RNG.standard_normal(400)
DR = 0.05 + 0.03 * RNG.standard_normal(400)


def perturbed(eps: float, name: str) -> np.ndarray:
    """Exact dead reckoning with the true parameters (finite-difference reference)."""
    dl, dr, b = DL, DR, B
    if name == "left_scale":
        dl = DL * (1 + eps)
    elif name == "right_scale":
        dr = DR * (1 + eps)
    elif name == "wheel_base":
        b = B + eps
    return integrate(dl, dr, b, (1.0, 2.0, 0.5))


@pytest.mark.parametrize("name", ["left_scale", "right_scale", "wheel_base"])
def test_sensitivities_match_finite_differences(name: str) -> None:
    traj = Trajectory.from_wheels(DL, DR, B, (1.0, 2.0, 0.5))
    s = sensitivities(traj)[name]
    h = 1e-6
    fd = (perturbed(h, name) - perturbed(-h, name)) / (2 * h)
    np.testing.assert_allclose(s, fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())


def test_gyro_bias_matches_finite_differences() -> None:
    dt = np.full(DL.size, 0.05)
    ds, dth = 0.5 * (DL + DR), (DR - DL) / B
    traj = Trajectory.from_increments(ds, dth, dt=dt)
    s = sensitivities(traj, ("gyro_bias",))["gyro_bias"]
    h = 1e-6

    def run(b: float) -> np.ndarray:
        t = Trajectory.from_increments(ds, dth - b * dt, dt=dt)  # true rate = read - bias
        return t.poses

    np.testing.assert_allclose(s, (run(h) - run(-h)) / (2 * h), rtol=1e-6, atol=1e-9)


def test_pose_error_is_linear_combination() -> None:
    traj = Trajectory.from_wheels(DL, DR, B)
    e = SystematicErrors(left_scale=0.01, right_scale=-0.004, wheel_base=0.002)
    s = sensitivities(traj)
    np.testing.assert_allclose(
        pose_error(traj, e),
        0.01 * s["left_scale"] - 0.004 * s["right_scale"] + 0.002 * s["wheel_base"],
        atol=1e-15,
    )
    # and to first order the nonlinear truth
    true = integrate(DL * 1.001, DR * 0.9996, B + 0.0002)
    est = pose_error(traj, SystematicErrors(0.001, -0.0004, 0.0002))
    assert np.abs(true - traj.poses - est).max() < 0.05 * np.abs(est).max()


def square_loop(side: float = 2.0, n: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """Counter-clockwise square: 4 x (straight side in n samples, 90 deg spot turn)."""
    q = np.pi / 2 * B / 2
    dl, dr = [], []
    for _ in range(4):
        dl += [side / n] * n + [-q]
        dr += [side / n] * n + [q]
    return np.array(dl), np.array(dr)


def test_uniform_scale_cancels_on_a_closed_path_turn_errors_do_not() -> None:
    dl, dr = square_loop()
    traj = Trajectory.from_wheels(dl, dr, B)
    assert np.allclose(traj.poses[-1, :2], 0.0, atol=1e-12)
    e = 0.01
    uniform = pose_error(traj, SystematicErrors(left_scale=e, right_scale=e, wheel_base=e * B))
    np.testing.assert_allclose(uniform[:, :2], e * traj.poses[:, :2], atol=1e-14)
    assert np.abs(uniform[-1]).max() < 1e-12  # e (p_N - p_0) = 0 on the closed loop
    assert np.abs(uniform[:, 2]).max() < 1e-15  # no turn changes
    wheels = pose_error(traj, SystematicErrors(left_scale=e, right_scale=e))
    assert wheels[-1, 2] == pytest.approx(2 * np.pi * e, rel=1e-12)
    base = pose_error(traj, SystematicErrors(wheel_base=0.004))
    assert base[-1, 2] == pytest.approx(-2 * np.pi * 0.004 / B, rel=1e-12)
    assert np.hypot(*base[-1, :2]) > 1e-3


def test_out_and_back_systematic_cancels_random_adds() -> None:
    """Chong & Kleeman 6.3's drive: 10 m forward, 10 m backward."""
    n = 200
    dl = np.concatenate((np.full(n, 0.05), np.full(n, -0.05)))
    traj = Trajectory.from_wheels(dl, dl, B)
    err = pose_error(traj, SystematicErrors(left_scale=0.01, right_scale=-0.01))
    mid = err[n]
    assert abs(mid[2]) > 0.4 and np.abs(err[-1]).max() < 1e-12  # reverses, cancels
    cov = dead_reckon(dl, dl, B, 0.001, 0.001).covs
    assert cov[-1, 2, 2] == pytest.approx(2 * cov[n, 2, 2], rel=1e-12)  # random adds

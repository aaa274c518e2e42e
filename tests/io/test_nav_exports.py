"""``odokit export nav2-amcl`` and ``robot-localization``: YAML that loads, with the
parameter names those packages declare, and the AMCL mapping checked independently."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from odokit.cli import main
from odokit.core.error_model import WheelNoise
from odokit.core.robot import DiffDrive
from odokit.errors import OdokitInputError
from odokit.io import nav2
from odokit.io.robot_file import write_robot
from odokit.io.robot_localization import FIELDS, ekf_yaml

ROBOT = DiffDrive(0.3, 0.1, 0.1, 1000)
NOISE = WheelNoise(2e-3, 2e-3)
# the parameters nav2's amcl declares that the export sets (ros-navigation/navigation2,
# nav2_amcl/src/amcl_node.cpp: declare_or_get_parameter("alpha1", ...), ...)
AMCL_DECLARED = {
    "alpha1", "alpha2", "alpha3", "alpha4", "alpha5", "robot_model_type",
    "update_min_d", "update_min_a", "odom_frame_id", "base_frame_id",
}  # fmt: skip
# robot_localization's (cra-ros-pkg/robot_localization, src/ros_filter.cpp and
# params/ekf.yaml): the node-wide ones, and the per-topic suffixes of odom0 / imu0
EKF_DECLARED = {"frequency", "two_d_mode", "publish_tf", "odom_frame", "base_link_frame",
                "world_frame", "map_frame"}  # fmt: skip
EKF_TOPIC = {"", "_config", "_differential", "_relative", "_queue_size",
             "_remove_gravitational_acceleration"}  # fmt: skip


def _sample_motion_odometry(
    alphas: np.ndarray, delta: tuple[float, float, float], n: int, rng: np.random.Generator
) -> np.ndarray:
    """nav2_amcl DifferentialMotionModel::odometryUpdate from the origin, for n samples."""
    dx, dy, dth = delta
    trans = math.hypot(dx, dy)
    rot1 = 0.0 if trans < 0.01 else math.atan2(dy, dx)
    rot2 = dth - rot1
    r1 = min(abs(rot1), abs(math.pi - abs(rot1)))
    r2 = min(abs(rot2), abs(math.pi - abs(rot2)))
    a1, a2, a3, a4 = alphas
    h1 = rot1 - rng.normal(0, math.sqrt(a1 * r1**2 + a2 * trans**2), n)
    ht = trans - rng.normal(0, math.sqrt(a3 * trans**2 + a4 * r1**2 + a4 * r2**2), n)
    h2 = rot2 - rng.normal(0, math.sqrt(a1 * r2**2 + a2 * trans**2), n)
    return np.stack([ht * np.cos(h1), ht * np.sin(h1), h1 + h2], axis=-1)


@pytest.mark.parametrize("delta", [(0.25, 0.0, 0.0), (0.24, 0.03, 0.2), (0.0, 0.0, 0.5)])
def test_amcl_covariance_matches_amcl_sampling(delta: tuple[float, float, float]) -> None:
    """The linearised covariance equals the sample covariance of AMCL's own sampler
    (small noise: linearisation exact to the sampling error)."""
    alphas = np.array([1e-4, 2e-4, 5e-5, 1e-5])
    rng = np.random.default_rng(7)
    s = _sample_motion_odometry(alphas, delta, 200_000, rng)
    want = np.cov(s.T)
    got = nav2.amcl_covariance(alphas, *delta)
    sd = np.sqrt(np.outer(np.diag(want), np.diag(want)))
    # sampling error of a covariance entry ~ sd * sqrt(2 / n) = 0.003 sd; 5 sigma
    np.testing.assert_allclose(got, want, atol=0.02 * sd.max() + 1e-15)
    np.testing.assert_allclose(np.diag(got), np.diag(want), rtol=0.02, atol=1e-15)


def test_fit_is_the_least_squares_optimum_and_reported() -> None:
    fit = nav2.fit_alphas(ROBOT, NOISE)
    assert all(a >= 0 for a in fit.alphas) and any(a > 0 for a in fit.alphas)
    assert fit.ratios.shape == (len(nav2.MOTIONS), 3)
    # on the straight 0.25 m update the standard deviations agree within a factor 2
    assert np.all((fit.ratios[0] > 0.5) & (fit.ratios[0] < 2.0))
    lines = fit.report().splitlines()
    assert "rms normalised residual" in lines[0] and len(lines) == 2 + len(nav2.MOTIONS)

    def rms(alphas: tuple[float, ...]) -> float:
        res = []
        for d, t in nav2.MOTIONS:
            pose, c = nav2.odokit_covariance(ROBOT, NOISE, d, t)
            s = np.sqrt(np.diag(c))
            ca = nav2.amcl_covariance(np.array(alphas), *pose)
            for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
                if min(c[i, i], c[j, j]) >= 1e-12 * c.max():
                    res.append((ca[i, j] - c[i, j]) / (s[i] * s[j]))
        return float(np.sqrt(np.mean(np.square(res))))

    assert rms(fit.alphas) == pytest.approx(fit.rms, rel=1e-9)
    for k in range(4):
        for f in (0.8, 1.25):
            a = list(fit.alphas)
            a[k] = a[k] * f if a[k] > 0 else 1e-6
            assert rms(tuple(a)) >= fit.rms - 1e-12


def test_export_nav2_amcl_yaml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = write_robot(tmp_path / "robot.toml", ROBOT, NOISE)
    out = tmp_path / "amcl.yaml"
    assert main(["export", "nav2-amcl", "--robot", str(robot), "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "rms normalised residual" in printed and "std ratio AMCL/odokit" in printed
    params = yaml.safe_load(out.read_text())["amcl"]["ros__parameters"]
    assert set(params) <= AMCL_DECLARED and {f"alpha{k}" for k in range(1, 6)} <= set(params)
    assert params["robot_model_type"] == "nav2_amcl::DifferentialMotionModel"
    fit = nav2.fit_alphas(ROBOT, NOISE)
    for k in range(4):
        assert params[f"alpha{k + 1}"] == pytest.approx(fit.alphas[k], rel=1e-5)
    assert main(["export", "nav2-amcl", "--robot", str(robot), "-o", str(out)]) == 2  # exists


def test_export_robot_localization_yaml(tmp_path: Path) -> None:
    robot = write_robot(tmp_path / "robot.toml", ROBOT, NOISE)
    out = tmp_path / "ekf.yaml"
    assert main(["export", "robot-localization", "--robot", str(robot), "-o", str(out)]) == 0
    params = yaml.safe_load(out.read_text())["ekf_filter_node"]["ros__parameters"]
    for name in params:
        topic = next((t for t in ("odom0", "imu0") if name.startswith(t)), None)
        assert name in EKF_DECLARED or (topic and name[len(topic) :] in EKF_TOPIC), name
    fused = [f for f, on in zip(FIELDS, params["odom0_config"], strict=True) if on]
    assert fused == ["vx", "vyaw"]
    assert params["odom0_differential"] is False and params["odom0_relative"] is False
    assert [f for f, on in zip(FIELDS, params["imu0_config"], strict=True) if on] == ["vyaw"]
    assert params["two_d_mode"] is True and params["odom0"] == "/odom"
    no_imu = yaml.safe_load(ekf_yaml(imu_topic=None))["ekf_filter_node"]["ros__parameters"]
    assert "imu0" not in no_imu


@pytest.mark.parametrize("bad", ["a b", "x: 1", "odom\nfoo: 1", "", "1abc", "-x"])
def test_names_validated_before_yaml(bad: str) -> None:
    with pytest.raises(OdokitInputError, match="ROS"):
        ekf_yaml(odom_topic=bad)
    with pytest.raises(OdokitInputError, match="ROS"):
        nav2.amcl_yaml(nav2.fit_alphas(ROBOT, NOISE), base_frame_id=bad)

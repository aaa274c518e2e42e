"""Stamps a bag cannot hold are one clear error (issue 21, item 18): a ROS 1 time is two
uint32 (no stamp before 1970), a ROS 2 stamp an int32 of seconds."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odokit.errors import OdokitInputError

pytest.importorskip("rosbags")
from odokit.io.rosbag_write import write_odometry

POSES = np.zeros((3, 3))
COVS = np.tile(np.eye(3) * 1e-6, (3, 1, 1))


@pytest.mark.parametrize("t", [[-1.5, -1.0, -0.5], [-(10**9), 0, 10**9]])
def test_ros1_refuses_stamps_before_1970_naming_the_message(tmp_path: Path, t: list[float]) -> None:
    with pytest.raises(OdokitInputError, match=r"fit a ROS 1 bag .* at message 0: write a ROS 2"):
        write_odometry(tmp_path / "o.bag", np.asarray(t), POSES, COVS)
    assert list(tmp_path.iterdir()) == []


def test_ros2_takes_stamps_before_1970(tmp_path: Path) -> None:
    write_odometry(tmp_path / "o", np.array([-1.5, -1.0, -0.5]), POSES, COVS)
    assert (tmp_path / "o" / "metadata.yaml").is_file()


def test_stamps_beyond_int32_seconds_are_refused(tmp_path: Path) -> None:
    t = np.array([0.0, 1.0, 2.0**31])
    beyond = r"ROS 2 stamp \(int32 s\), got 2\.14748365e\+09 s at message 2"
    with pytest.raises(OdokitInputError, match=beyond):
        write_odometry(tmp_path / "o", t, POSES, COVS)

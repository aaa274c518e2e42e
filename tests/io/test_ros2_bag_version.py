"""ROS 2 bags Humble opens: the metadata version written, and its ``offered_qos_profiles``
in the form ROS 2 Humble's reader takes (rosbag2 branch humble,
rosbag2_storage/src/rosbag2_storage/metadata_io.cpp: ``node["offered_qos_profiles"]
.as<std::string>()``; rosbag2_transport/src/rosbag2_transport/qos.cpp: integer policies)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("rosbags")

from odokit.cli import main
from odokit.errors import OdokitInputError
from odokit.io.rosbag import HUMBLE_BAG_VERSION
from odokit.io.rosbag_write import write_odometry


def _humble_reads(metadata: dict) -> None:  # type: ignore[type-arg]
    """What Humble's YAML decoding of the metadata asks of each field it reads."""
    info = metadata["rosbag2_bagfile_information"]
    assert isinstance(info["version"], int)
    for key in ("storage_identifier", "compression_format", "compression_mode"):
        assert isinstance(info[key], str)
    for t in info["topics_with_message_count"]:
        qos = t["topic_metadata"]["offered_qos_profiles"]
        assert isinstance(qos, str)  # version 9 writes a list: Humble's bad conversion
        for profile in yaml.safe_load(qos) or []:
            for key in ("history", "reliability", "durability", "liveliness", "depth"):
                assert isinstance(profile[key], int)
    assert [f["path"] for f in info["files"]] == info["relative_file_paths"]


def _bag(tmp: Path, **kw: object) -> Path:
    poses, covs = np.zeros((3, 3)), np.zeros((3, 3, 3))
    t = np.array([1, 2, 3], dtype=np.int64) * 10**9
    return write_odometry(tmp / "out", t, poses, covs, **kw)  # type: ignore[arg-type]


def test_default_bag_is_version_8_humble_reads(tmp_path: Path) -> None:
    assert HUMBLE_BAG_VERSION == 8
    meta = yaml.safe_load((_bag(tmp_path) / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["version"] == 8
    _humble_reads(meta)


def test_version_9_on_request(tmp_path: Path) -> None:
    meta = yaml.safe_load((_bag(tmp_path, bag_version=9) / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["version"] == 9
    with pytest.raises(AssertionError):
        _humble_reads(meta)  # the qos profiles as a list: what Humble cannot read
    with pytest.raises(OdokitInputError, match="bag_version"):
        _bag(tmp_path / "x", bag_version=5)


def test_ros_odometry_and_example_bags_open_in_humble(tmp_path: Path) -> None:
    assert main(["example-data", str(tmp_path / "ex")]) == 0
    _humble_reads(yaml.safe_load((tmp_path / "ex/joint_states/metadata.yaml").read_text()))
    args = [
        "ros-odometry",
        str(tmp_path / "ex/joint_states"),
        "--robot",
        str(tmp_path / "ex/robot.toml"),
    ]
    assert main([*args, "-o", str(tmp_path / "o8")]) == 0
    _humble_reads(yaml.safe_load((tmp_path / "o8/metadata.yaml").read_text()))
    assert main([*args, "-o", str(tmp_path / "o9"), "--bag-version", "9"]) == 0
    meta9 = yaml.safe_load((tmp_path / "o9/metadata.yaml").read_text())
    assert meta9["rosbag2_bagfile_information"]["version"] == 9

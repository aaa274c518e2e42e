"""DDS stays on this machine: the Fast DDS profile and the environment of every rclpy
process the project starts (odokit node, tests, benchmarks) reach loopback only."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from odokit.errors import OdokitInputError
from odokit.io import ros2_dds as dds

ROOT = Path(__file__).resolve().parents[2]
P = dds.LOOPBACK_PROFILE


def test_the_profile_is_loopback_only() -> None:
    dds.check_profile(P)
    assert "<useBuiltinTransports>false</useBuiltinTransports>" in P
    assert "Multicast" not in P


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (
            (
                "<address>127.0.0.1</address>\n        </interfaceWhiteList>",
                "<address>192.168.1.20</address>\n        </interfaceWhiteList>",
            ),
            "not a loopback",
        ),
        (
            (
                "<interfaceWhiteList>\n          <address>127.0.0.1</address>\n        "
                "</interfaceWhiteList>",
                "",
            ),
            "no whitelist",
        ),
        (("<useBuiltinTransports>false", "<useBuiltinTransports>true"), "useBuiltinTransports"),
        (("<type>SHM</type>", "<type>TCPv4</type>"), "TCPv4"),
        (
            (
                "<initialPeersList>\n            <locator><udpv4><address>127.0.0.1",
                "<initialPeersList>\n            <locator><udpv4><address>10.0.0.7",
            ),
            "not a loopback",
        ),
        (("</builtin>", "<metatrafficMulticastLocatorList/></builtin>"), "Multicast"),
        (("<metatrafficUnicastLocatorList>", "<x>"), "metatrafficUnicast"),
    ],
)
def test_a_profile_reaching_beyond_loopback_is_refused(change: tuple[str, str], match: str) -> None:
    old, new = change
    assert old in P
    if match == "metatrafficUnicast":
        bad = P.replace("<metatrafficUnicastLocatorList>", "<x>").replace(
            "</metatrafficUnicastLocatorList>", "</x>"
        )
    else:
        bad = P.replace(old, new)
    with pytest.raises(OdokitInputError, match=match):
        dds.check_profile(bad)


def test_the_environment(tmp_path: Path) -> None:
    base = {"ROS_STATIC_PEERS": "192.168.0.3", "FASTRTPS_DEFAULT_PROFILES_FILE": "/x.xml"}
    env = dds.loopback_env(7, tmp_path / "p.xml", base=base)
    dds.check_env(env)
    assert env["ROS_DOMAIN_ID"] == "7" and "ROS_STATIC_PEERS" not in env
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in env
    for key, value in [
        ("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp"),
        ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
        ("ROS_DOMAIN_ID", ""),
        ("ROS_DISCOVERY_SERVER", "10.1.1.1:11811"),
        (dds.PROFILE_ENV, str(tmp_path / "missing.xml")),
        ("FASTRTPS_DEFAULT_PROFILES_FILE", "/other.xml"),
    ]:
        with pytest.raises(OdokitInputError):
            dds.check_env({**env, key: value})
    (tmp_path / "bad.xml").write_text(P.replace("<type>SHM</type>", "<type>UDPv6</type>"))
    with pytest.raises(OdokitInputError, match="UDPv6"):
        dds.check_env({**env, dds.PROFILE_ENV: str(tmp_path / "bad.xml")})
    with pytest.raises(OdokitInputError, match="domain_id"):
        dds.loopback_env(232)


def test_the_node_command_sets_loopback_before_rclpy(monkeypatch: pytest.MonkeyPatch) -> None:
    import os

    from odokit.io.ros2_node import prepare_env

    monkeypatch.setenv("ROS_DOMAIN_ID", "9")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    prepare_env(network=False)
    dds.check_env(dict(os.environ))
    assert os.environ["ROS_DOMAIN_ID"] == "9"


def test_every_rclpy_process_of_the_project_goes_through_the_checked_env() -> None:
    """A file of tests/ or benchmarks/ that starts rclpy or the node does so through
    ros2_live's helpers (which check :func:`check_env`), ``loopback_env`` + check_env, or
    ``odokit node`` without ``--network``; no documented command passes --network."""
    for doc in ("README.md", "docs/cli.md", "docs/ros2_node.md"):
        for line in (ROOT / doc).read_text().splitlines():
            assert not (line.startswith("odokit node") and "--network" in line), line
    starts = re.compile(r"rclpy\.init|odokit\.io\.ros2_node|\[\"node\"|odokit node")
    for folder in ("tests", "benchmarks", "examples"):
        for f in (ROOT / folder).rglob("*.py"):
            text = f.read_text()
            if f.name in ("ros2_live.py", "test_ros2_dds.py") or not starts.search(text):
                continue
            safe = ("dds_env(" in text or "start_node(" in text) or (
                "loopback_env(" in text and "check_env(" in text
            )
            # `odokit node` itself keeps DDS on loopback unless given --network
            safe = safe or ("odokit node" in text and "--network" not in text)
            assert safe, f"{f.relative_to(ROOT)} starts rclpy without the loopback environment"

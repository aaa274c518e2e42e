"""DDS that stays on this machine: the environment and Fast DDS profile of every rclpy process.

odokit's ROS 2 node, its tests, examples and benchmarks start rclpy only in an
environment made by :func:`loopback_env`:

- ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp``;
- ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: rmw_fastrtps clears the multicast
  discovery locators and adds ``127.0.0.1`` as the only discovery peer
  (``rmw_fastrtps_shared_cpp/src/participant.cpp``);
- ``ROS_DOMAIN_ID``: the caller's own (tests and benchmarks each pick one);
- ``FASTDDS_DEFAULT_PROFILES_FILE``: the profile :data:`LOOPBACK_PROFILE` (written by
  :func:`write_profile`): the built-in transports off, one UDPv4 transport whitelisted to
  ``127.0.0.1`` and shared memory, discovery and user traffic on ``127.0.0.1`` unicast
  locators only, the initial peer ``127.0.0.1``; no multicast locator at all. The
  deprecated ``FASTRTPS_DEFAULT_PROFILES_FILE`` is removed (a stale one could name
  another profile).

What is checked (:func:`check_profile`, :func:`check_env`; tests/io/test_ros2_dds.py also
looks at the sockets of a running node): every transport of the profile is SHM or UDPv4
with a whitelist of loopback addresses only, the built-in transports are off, every
locator and peer is a loopback address, and the environment has the four settings above.
"""

from __future__ import annotations

import ipaddress
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

from odokit.errors import OdokitInputError

__all__ = [
    "LOOPBACK_PROFILE",
    "PROFILE_ENV",
    "check_env",
    "check_profile",
    "loopback_env",
    "write_profile",
]

PROFILE_ENV = "FASTDDS_DEFAULT_PROFILES_FILE"
_OLD_PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
_NS = "{http://www.eprosima.com}"

LOOPBACK_PROFILE = """\
<?xml version="1.0" encoding="UTF-8" ?>
<!-- odokit: DDS on this machine only (loopback UDP and shared memory, no multicast) -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>odokit_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>odokit_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="odokit_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>odokit_udp_loopback</transport_id>
          <transport_id>odokit_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def write_profile(path: str | Path | None = None) -> Path:
    """Write :data:`LOOPBACK_PROFILE` to ``path`` (default: a file in the temporary
    folder, the same for every call of this user); its path."""
    if path is None:
        path = Path(tempfile.gettempdir()) / f"odokit_fastdds_loopback_{os.getuid()}.xml"
    p = Path(path)
    if not (p.is_file() and p.read_text() == LOOPBACK_PROFILE):
        tmp = p.with_name(f".{p.name}.{os.getpid()}.tmp")
        tmp.write_text(LOOPBACK_PROFILE)
        os.replace(tmp, p)
    return p


def loopback_env(
    domain_id: int,
    profile: str | Path | None = None,
    base: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """The environment of an rclpy process whose DDS stays on this machine: ``base``
    (default ``os.environ``) with the settings of the module docstring, ``ROS_DOMAIN_ID``
    ``domain_id`` (0..101, the range whose ports every RMW supports)."""
    if isinstance(domain_id, bool) or not isinstance(domain_id, int) or not 0 <= domain_id <= 101:
        raise OdokitInputError(f"Expected `domain_id` in 0..101, got {domain_id!r}")
    env = dict(os.environ if base is None else base)
    env.pop(_OLD_PROFILE_ENV, None)
    env.update(
        RMW_IMPLEMENTATION="rmw_fastrtps_cpp",
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_DOMAIN_ID=str(domain_id),
        **{PROFILE_ENV: str(write_profile(profile))},
    )
    env.pop("ROS_STATIC_PEERS", None)  # peers beyond localhost
    env.pop("ROS_DISCOVERY_SERVER", None)
    env.pop("ROS_LOCALHOST_ONLY", None)  # the deprecated switch, superseded by the range
    return env


def _loopback(address: str, where: str) -> None:
    try:
        ok = ipaddress.ip_address(address.strip()).is_loopback
    except ValueError:
        ok = address.strip() == "localhost"
    if not ok:
        raise OdokitInputError(f"the DDS profile {where} {address!r}, not a loopback address")


def check_profile(xml: str) -> None:
    """Raise :class:`OdokitInputError` unless the Fast DDS profile ``xml`` keeps every
    participant on loopback or shared memory (module docstring)."""
    root = ET.fromstring(xml)
    transports = {}
    for td in root.iter(f"{_NS}transport_descriptor"):
        tid = td.findtext(f"{_NS}transport_id", "").strip()
        kind = td.findtext(f"{_NS}type", "").strip()
        transports[tid] = kind
        if kind == "UDPv4":
            allowed = [a.text or "" for a in td.iter(f"{_NS}address")]
            allowed += [i.get("name", "") for i in td.iter(f"{_NS}interface")]
            if not allowed:
                raise OdokitInputError(
                    f"the DDS profile's UDPv4 transport {tid!r} has no whitelist"
                )
            for a in allowed:
                _loopback(a, f"transport {tid!r} allows")
        elif kind != "SHM":
            raise OdokitInputError(f"the DDS profile has a {kind!r} transport {tid!r}")
    participants = list(root.iter(f"{_NS}participant"))
    if not participants:
        raise OdokitInputError("the DDS profile has no participant profile")
    for part in participants:
        name = part.get("profile_name", "?")
        builtin = part.findtext(f".//{_NS}useBuiltinTransports", "").strip().lower()
        if builtin != "false":
            raise OdokitInputError(f"participant {name!r}: useBuiltinTransports is not false")
        used = [t.text.strip() for t in part.iter(f"{_NS}transport_id") if t.text]
        if not used or any(t not in transports for t in used):
            raise OdokitInputError(f"participant {name!r}: user transports {used} not all defined")
        for tag in ("metatrafficMulticastLocatorList", "defaultMulticastLocatorList"):
            if part.find(f".//{_NS}{tag}") is not None:
                raise OdokitInputError(f"participant {name!r} has a {tag}")
        unicast = part.find(f".//{_NS}metatrafficUnicastLocatorList")
        if unicast is None or not list(unicast.iter(f"{_NS}address")):
            # without one, Fast DDS listens for discovery on multicast 239.255.0.1
            raise OdokitInputError(f"participant {name!r}: no metatrafficUnicastLocatorList")
        for loc in part.iter(f"{_NS}locator"):
            for el in loc.iter(f"{_NS}address"):
                _loopback(el.text or "", f"participant {name!r} has the locator")


def check_env(env: Mapping[str, str]) -> None:
    """Raise :class:`OdokitInputError` unless ``env`` is one :func:`loopback_env` makes:
    Fast DDS, localhost discovery, a domain id, and a profile that passes
    :func:`check_profile` (read from its file)."""
    want = {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    for key, value in want.items():
        if env.get(key) != value:
            raise OdokitInputError(f"{key} is {env.get(key)!r}, not {value!r}")
    if not env.get("ROS_DOMAIN_ID", "").isdigit():
        raise OdokitInputError(f"ROS_DOMAIN_ID is {env.get('ROS_DOMAIN_ID')!r}, not a number")
    for key in ("ROS_STATIC_PEERS", "ROS_DISCOVERY_SERVER"):
        if env.get(key):
            raise OdokitInputError(f"{key} is set ({env[key]!r}): peers beyond this machine")
    path = env.get(PROFILE_ENV)
    if not path or not Path(path).is_file():
        raise OdokitInputError(f"{PROFILE_ENV} names no file ({path!r})")
    old = env.get(_OLD_PROFILE_ENV)
    if old and old != path:
        raise OdokitInputError(f"{_OLD_PROFILE_ENV} names another profile ({old!r})")
    check_profile(Path(path).read_text())

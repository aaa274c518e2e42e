"""``tf2_msgs/TFMessage`` for the tests, built from its definition where PyPI has no wheel.

Every ROS 2 install has ``tf2_msgs``; ROS 2 Kilted's PyPI wheels do not (there is no
``ros-kilted-tf2-msgs``). The node imports it at run time and publishes /tf when it is
there. To test that, this builds a ``tf2_msgs`` package holding the one message
``TFMessage`` (``geometry_msgs/TransformStamped[] transforms``, the definition of
geometry2's tf2_msgs, so its type name, hash and wire format are the real ones) with
the ROS 2 generators of the extra ``ros2-build`` (rosidl_default_generators, ament_cmake),
CMake and the system's C/C++ compiler, once per virtual environment, into
``<venv>/odokit-tf2-msgs``. Where any of that is missing, :func:`ensure_tf2_msgs` says
why and the /tf tests skip with that reason.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from hang_guard import HANG_GUARD_S

PREFIX = Path(sys.prefix) / "odokit-tf2-msgs"
PACKAGE_XML = """<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.0.0</version>
  <description>tf2_msgs/TFMessage only, built for odokit's tests</description>
  <maintainer email="odokit@example.invalid">odokit</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
"""
CMAKELISTS = """cmake_minimum_required(VERSION 3.16)
project(tf2_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
# the wheels' exported targets name the Python include folder of the machine that built them
foreach(pkg geometry_msgs std_msgs builtin_interfaces)
  if(TARGET ${pkg}::${pkg}__rosidl_generator_py)
    set_target_properties(${pkg}::${pkg}__rosidl_generator_py PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS}")
  endif()
endforeach()
rosidl_generate_interfaces(${PROJECT_NAME} "msg/TFMessage.msg" DEPENDENCIES geometry_msgs)
ament_package()
"""
# dependency order, for preloading into a process already running
LIBS = (
    "libtf2_msgs__rosidl_generator_c.so",
    "libtf2_msgs__rosidl_typesupport_c.so",
    "libtf2_msgs__rosidl_typesupport_fastrtps_c.so",
    "libtf2_msgs__rosidl_typesupport_introspection_c.so",
    "libtf2_msgs__rosidl_generator_py.so",
)


def site_packages(prefix: Path = PREFIX) -> Path:
    v = sysconfig.get_python_version()
    return prefix / "lib" / f"python{v}" / "site-packages"


def _missing() -> str | None:
    share = Path(sys.prefix) / "share"
    for pkg in ("rosidl_default_generators", "ament_cmake", "geometry_msgs"):
        if not (share / pkg).is_dir():
            return f"{pkg} is not installed (pip install 'odokit[ros2-build]')"
    for tool in ("cmake", "c++", "cc"):
        if (
            shutil.which(
                tool, path=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"
            )
            is None
        ):
            return f"no {tool} on PATH to build tf2_msgs"
    return None


def ensure_tf2_msgs(prefix: Path = PREFIX) -> str | None:
    """Build tf2_msgs into ``prefix`` unless done; None when it is there, else why not."""
    if (site_packages(prefix) / "tf2_msgs" / "msg" / "_tf_message.py").is_file():
        return None
    why = _missing()
    if why:
        return why
    work = prefix.with_name(prefix.name + ".build")
    shutil.rmtree(work, ignore_errors=True)
    src = work / "tf2_msgs"
    (src / "msg").mkdir(parents=True)
    (src / "msg" / "TFMessage.msg").write_text("geometry_msgs/TransformStamped[] transforms\n")
    (src / "package.xml").write_text(PACKAGE_XML)
    (src / "CMakeLists.txt").write_text(CMAKELISTS)
    bindir = str(Path(sys.executable).parent)
    env = {
        **os.environ,
        "AMENT_PREFIX_PATH": sys.prefix,
        "CMAKE_PREFIX_PATH": sys.prefix,
        "PATH": f"{bindir}{os.pathsep}{os.environ.get('PATH', '')}",
    }
    steps = [
        [
            "cmake",
            "-S",
            str(src),
            "-B",
            str(work / "build"),
            f"-DCMAKE_INSTALL_PREFIX={work / 'install'}",
            f"-DPython3_EXECUTABLE={sys.executable}",
            "-DBUILD_TESTING=OFF",
        ],
        ["cmake", "--build", str(work / "build"), "-j2"],
        ["cmake", "--install", str(work / "build")],
    ]
    for cmd in steps:
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=HANG_GUARD_S)
        if r.returncode != 0:
            tail = (r.stdout + r.stderr)[-1600:]
            return f"building tf2_msgs failed ({cmd[1]}): {tail}"
    shutil.rmtree(prefix, ignore_errors=True)
    os.replace(work / "install", prefix)
    shutil.rmtree(work, ignore_errors=True)
    return None


def tf2_msgs_env(env: dict[str, str], prefix: Path = PREFIX) -> dict[str, str]:
    """``env`` with the built tf2_msgs importable (PYTHONPATH, LD_LIBRARY_PATH)."""
    out = dict(env)
    for key, value in (
        ("PYTHONPATH", str(site_packages(prefix))),
        ("LD_LIBRARY_PATH", str(prefix / "lib")),
    ):
        out[key] = os.pathsep.join(p for p in (value, env.get(key, "")) if p)
    return out


def load_tf2_msgs(prefix: Path = PREFIX) -> None:
    """Make the built tf2_msgs importable in this (running) process: its libraries
    preloaded, its folders on sys.path and LD_LIBRARY_PATH (rosidl's type support
    dispatch looks libraries up there when a publisher is made)."""
    for lib in LIBS:
        ctypes.CDLL(str(prefix / "lib" / lib), mode=ctypes.RTLD_GLOBAL)
    sys.path.insert(0, str(site_packages(prefix)))
    lp = os.environ.get("LD_LIBRARY_PATH", "")
    os.environ["LD_LIBRARY_PATH"] = os.pathsep.join(p for p in (str(prefix / "lib"), lp) if p)

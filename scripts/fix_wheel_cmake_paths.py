"""Rewrite the build-machine include paths baked into the ROS wheels' CMake configs.

The ros-* wheels are built in a manylinux container, so the rosidl_generator_py
export files under <venv>/share hard-code e.g. /opt/python/cp311-cp311/include/python3.11
and .../site-packages/numpy/_core/include.  CMake rejects non-existent
INTERFACE_INCLUDE_DIRECTORIES, which breaks rosidl generation of our own interfaces.
Only these two include paths are rewritten; running it again is a no-op.

Usage: <venv>/bin/python scripts/fix_wheel_cmake_paths.py
"""

import pathlib
import re
import sys
import sysconfig

import numpy

BUILD_PREFIX = r"/opt/python/cp3\d+-cp3\d+"
REWRITES = [
    (
        re.compile(BUILD_PREFIX + r"/lib/python3\.\d+/site-packages/numpy/_core/include"),
        numpy.get_include(),
    ),
    (re.compile(BUILD_PREFIX + r"/include/python3\.\d+"), sysconfig.get_paths()["include"]),
]


def main() -> int:
    share = pathlib.Path(sys.prefix, "share")
    changed = 0
    for path in share.glob("*/cmake/*.cmake"):
        text = path.read_text()
        new = text
        for pattern, real in REWRITES:
            new = pattern.sub(lambda _, real=real: real, new)  # lambda: no escape processing
        if new != text:
            path.write_text(new)
            changed += 1
    if changed:
        print(f"[setup] fixed wheel include paths in {changed} CMake files under {share}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

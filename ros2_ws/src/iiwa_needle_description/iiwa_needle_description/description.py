"""Where the robot's description lives, and the names in it (no MuJoCo or ROS imports: the planner,
the simulator and the offline tools all use it)."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

PACKAGE = "iiwa_needle_description"
URDF_NAME = "iiwa7_needle.urdf"
JOINT_NAMES = tuple(f"iiwa_joint_{i}" for i in range(1, 8))
START_POSE = "seed_start"  # the named pose a simulated robot starts in unless told otherwise


class DescriptionError(ValueError):
    """A description file is missing or malformed; the message names the file and the field."""


def share_directory() -> Path:
    """The installed share directory of this package, or its source tree (a checkout without an
    install: no AMENT_PREFIX_PATH)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory(PACKAGE))
    except (ImportError, LookupError, OSError):
        return Path(__file__).resolve().parents[1]


def _existing(path: Path, what: str) -> Path:
    if not path.exists():
        raise FileNotFoundError(
            f"{what} not found at {path}: run `make setup` and `source scripts/env.sh`"
        )
    return path


def urdf_path() -> Path:
    """The one robot description: every kinematic number lives in this file."""
    return _existing(share_directory() / "urdf" / URDF_NAME, "robot description")


def problems_directory() -> Path:
    return _existing(share_directory() / "problems", "problem directory")


@lru_cache(maxsize=1)
def named_poses() -> dict[str, np.ndarray]:
    """Named configurations of the robot [rad, iiwa_joint_1..7] from config/poses.yaml."""
    path = _existing(share_directory() / "config" / "poses.yaml", "named poses")
    try:
        entries = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as error:
        raise DescriptionError(f"{path}: {error}") from None
    poses = {}
    for name, values in entries.items():
        q = np.asarray(values, dtype=float)
        if q.shape != (len(JOINT_NAMES),) or not np.all(np.isfinite(q)):
            raise DescriptionError(
                f"{path}: pose {name!r} must be {len(JOINT_NAMES)} finite angles [rad]"
            )
        q.setflags(write=False)
        poses[name] = q
    return poses


def named_pose(name: str) -> np.ndarray:
    """A named configuration (a copy), or DescriptionError naming the known ones."""
    poses = named_poses()
    if name not in poses:
        raise DescriptionError(f"unknown pose {name!r}; known: {', '.join(sorted(poses))}")
    return poses[name].copy()


@lru_cache(maxsize=1)
def velocity_limits() -> np.ndarray:
    """Each joint's velocity limit [rad/s, JOINT_NAMES order], from the URDF."""
    from xml.etree import ElementTree

    joints = {j.get("name"): j for j in ElementTree.parse(urdf_path()).getroot().iter("joint")}
    limits = np.array([float(joints[name].find("limit").get("velocity")) for name in JOINT_NAMES])
    limits.setflags(write=False)
    return limits

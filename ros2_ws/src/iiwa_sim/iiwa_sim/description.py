"""Where the one robot description lives (no MuJoCo or ROS imports: the planner core uses it too)."""
from __future__ import annotations

import os
from pathlib import Path

URDF_NAME = "iiwa7_needle.urdf"
JOINT_NAMES = tuple(f"iiwa_joint_{i}" for i in range(1, 8))


def urdf_path() -> Path:
    """$RCM_ROBOT_URDF, the installed iiwa_sim share directory, or this package's source tree."""
    override = os.environ.get("RCM_ROBOT_URDF")
    if override:
        path = Path(override)
    else:
        try:
            from ament_index_python.packages import get_package_share_directory
            path = Path(get_package_share_directory("iiwa_sim")) / "models" / URDF_NAME
        except (ImportError, LookupError, OSError):
            # Not installed or no AMENT_PREFIX_PATH: a source checkout.
            path = Path(__file__).resolve().parents[1] / "models" / URDF_NAME
    if not path.is_file():
        raise FileNotFoundError(f"robot description not found at {path}: run `make setup` and "
                                "`source scripts/env.sh`, or set RCM_ROBOT_URDF")
    return path

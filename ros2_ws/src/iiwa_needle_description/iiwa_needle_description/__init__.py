"""The KUKA LBR iiwa 7 R800 with its needle, as every part of rcm-planner sees it (no ROS imports):
the URDF and its joint names, named poses, planning problems and their scene shapes. The MuJoCo
model generated from the URDF (mjcf) and offscreen pictures of it (render) are imported on
demand."""

from .description import (
    JOINT_NAMES,
    START_POSE,
    DescriptionError,
    named_pose,
    named_poses,
    problems_directory,
    share_directory,
    urdf_path,
    velocity_limits,
)
from .problems import (
    Configuration,
    ProblemError,
    ProblemFile,
    available_problems,
    load_problem_file,
    load_scene,
    problem_path,
)
from .scene import ROLE_RGBA, SceneError, Shape, parse_shapes, rpy_matrix

__all__ = [
    "JOINT_NAMES",
    "START_POSE",
    "DescriptionError",
    "named_pose",
    "named_poses",
    "problems_directory",
    "share_directory",
    "urdf_path",
    "velocity_limits",
    "Configuration",
    "ProblemError",
    "ProblemFile",
    "available_problems",
    "load_problem_file",
    "load_scene",
    "problem_path",
    "ROLE_RGBA",
    "SceneError",
    "Shape",
    "parse_shapes",
    "rpy_matrix",
]

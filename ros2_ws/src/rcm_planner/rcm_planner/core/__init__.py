"""rcm_planner.core: the planning library (no ROS). Robot model, RCM constraint, validity checks,
projection onto the RCM manifold, problems."""
from .checks import CheckReport, CheckSettings, CheckValue, EdgeReport, ValidityChecker
from .constraint import ConstraintError, RcmConstraint, ToolGeometry, tool_geometry
from .obstacles import Obstacle, ObstacleError
from .problem import Problem, ProblemError, available_problems, config_dir, load_problem
from .projection import ProjectionResult, project_to_rcm, rcm_residual, rcm_residual_jacobian
from .robot import JOINT_NAMES, RobotData, RobotModel, default_urdf_path

__all__ = [
    "CheckReport", "CheckSettings", "CheckValue", "EdgeReport", "ValidityChecker",
    "ConstraintError", "RcmConstraint", "ToolGeometry", "tool_geometry",
    "Obstacle", "ObstacleError",
    "Problem", "ProblemError", "available_problems", "config_dir", "load_problem",
    "ProjectionResult", "project_to_rcm", "rcm_residual", "rcm_residual_jacobian",
    "JOINT_NAMES", "RobotData", "RobotModel", "default_urdf_path",
]

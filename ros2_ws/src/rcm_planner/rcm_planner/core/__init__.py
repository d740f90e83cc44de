"""rcm_planner.core: the planning library (no ROS). Robot model, RCM constraint, validity checks,
projection onto the RCM manifold, problems, planners, post-processing, metrics."""
from .checks import CheckReport, CheckSettings, CheckValue, EdgeReport, ValidityChecker
from .constraint import ConstraintError, RcmConstraint, ToolGeometry, tool_geometry
from .metrics import PlanMetrics, path_metrics
from .obstacles import Obstacle, ObstacleError
from .planners import PLANNERS
from .planning import ErrorCode, PlannerSettings, PlanRequest, PlanResult, RcmPlanner
from .postprocess import TimedTrajectory
from .problem import Problem, ProblemError, available_problems, load_problem, problem_path
from .projection import ProjectionResult, project_to_rcm, rcm_residual, rcm_residual_jacobian
from .robot import JOINT_NAMES, RobotData, RobotModel, default_urdf_path

__all__ = [
    "CheckReport", "CheckSettings", "CheckValue", "EdgeReport", "ValidityChecker",
    "ConstraintError", "RcmConstraint", "ToolGeometry", "tool_geometry",
    "PlanMetrics", "path_metrics", "Obstacle", "ObstacleError", "PLANNERS",
    "ErrorCode", "PlannerSettings", "PlanRequest", "PlanResult", "RcmPlanner", "TimedTrajectory",
    "Problem", "ProblemError", "available_problems", "load_problem", "problem_path",
    "ProjectionResult", "project_to_rcm", "rcm_residual", "rcm_residual_jacobian",
    "JOINT_NAMES", "RobotData", "RobotModel", "default_urdf_path",
]

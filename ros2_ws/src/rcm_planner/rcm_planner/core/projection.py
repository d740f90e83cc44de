"""Projection onto the RCM manifold {q : the tool axis passes through the port point}.

The residual is codimension 2: the port point's coordinates along the flange x and y axes, measured
from the tool base (the tool lies on the flange z axis). Its zero set is the manifold that
constrained planners (Berenson's CBiRRT, OMPL's ProjectedStateSpace) sample and step on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .robot import RobotData


def rcm_residual(robot_data: RobotData, q: np.ndarray, point: np.ndarray) -> np.ndarray:
    """[x . (p - b), y . (p - b)] with b the tool base and x, y the flange axes [m]."""
    robot_data.update(q)
    pose = robot_data.flange_pose()
    return pose.rotation[:, :2].T @ (point - pose.translation)


def rcm_residual_jacobian(
    robot_data: RobotData, q: np.ndarray, point: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Residual (2,) and its Jacobian (2, 7). Leaves robot_data updated at q, with Jacobians."""
    robot_data.update(q, jacobians=True)
    pose = robot_data.flange_pose()
    jacobian = robot_data.flange_jacobian()
    axes = pose.rotation[:, :2]
    x, y, z = point - pose.translation
    # d/dt axis . (p - b) = (w x axis) . (p - b) - axis . v = (axis x (p - b)) . w - axis . v, and
    # axis x o = -[o]x axis (written out: np.cross costs more than the rest of this function).
    crosses = -np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]) @ axes
    return axes.T @ np.array([x, y, z]), crosses.T @ jacobian[3:] - axes.T @ jacobian[:3]


@dataclass(frozen=True)
class ProjectionResult:
    q: np.ndarray
    residual: float  # [m] norm of the final residual
    iterations: int
    converged: bool


def project_to_rcm(
    robot_data: RobotData,
    q: np.ndarray,
    point: np.ndarray,
    *,
    tolerance: float = 1e-9,
    max_iterations: int = 30,
    damping: float = 1e-6,
    max_step: float = 0.5,
) -> ProjectionResult:
    """Damped minimum-norm Gauss-Newton from q onto the RCM manifold, inside the joint limits.

    Minimum norm keeps the result near q (the closest manifold point to first order). A step is
    capped at `max_step` rad so that a far-off start cannot jump across the workspace.
    """
    robot = robot_data.robot
    q = np.clip(np.asarray(q, dtype=float), robot.lower, robot.upper)
    for iteration in range(max_iterations + 1):
        residual, jacobian = rcm_residual_jacobian(robot_data, q, point)
        norm = float(np.linalg.norm(residual))
        if norm <= tolerance:
            return ProjectionResult(q, norm, iteration, True)
        if iteration == max_iterations:
            break
        step = -jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping * np.eye(2), residual)
        largest = float(np.max(np.abs(step)))
        if largest > max_step:
            step *= max_step / largest
        q = np.clip(q + step, robot.lower, robot.upper)
    return ProjectionResult(q, norm, max_iterations, False)

"""Inverse kinematics for a needle-tip target under the RCM: the tip at the target while the tool
axis passes through the port (3 + 2 equations in 7 joints), then every check."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .checks import CheckReport, ValidityChecker
from .projection import rcm_residual_jacobian
from .robot import RobotData

MAX_TASK_STEP = 0.3  # rad per iteration, largest joint
NULL_SPACE_GAIN = 0.5  # per iteration, of the way back to the seed within the task's null space
MAX_NULL_STEP = 0.05  # rad per iteration, largest joint
NULL_SPACE_UNTIL = 1e-4  # m of residual


def _capped(step: np.ndarray, largest: float) -> np.ndarray:
    biggest = float(np.max(np.abs(step)))
    return step * (largest / biggest) if biggest > largest else step


@dataclass(frozen=True)
class TipIkResult:
    q: np.ndarray | None
    tip_error: float  # m, of the best attempt
    report: CheckReport | None  # checks of the best converged attempt (None if none converged)
    reason: str = ""


def tip_residual_jacobian(data: RobotData, q: np.ndarray, target: np.ndarray, point: np.ndarray):
    rcm, rcm_jacobian = rcm_residual_jacobian(data, q, point)  # also updates data at q
    jacobian = data.flange_jacobian()
    tip = data.tip_position()
    lever = tip - data.flange_pose().translation
    # v_tip = v_flange + w x lever = v_flange - [lever]x w
    skew = np.array(
        [[0.0, -lever[2], lever[1]], [lever[2], 0.0, -lever[0]], [-lever[1], lever[0], 0.0]]
    )
    tip_jacobian = jacobian[:3] - skew @ jacobian[3:]
    return np.concatenate([tip - target, rcm]), np.vstack([tip_jacobian, rcm_jacobian])


def track_tip(
    data: RobotData,
    q: np.ndarray,
    target,
    anchor,
    *,
    tolerance: float,
    iterations: int,
    damping: float = 1e-10,
) -> tuple[np.ndarray, float]:
    """Minimum-norm Gauss-Newton steps from q (the arm moves as little as the task needs) until the
    tip is at `target` with the axis through `anchor`, within the joint limits. Returns the
    configuration and its residual [m]; converged when that is <= tolerance."""
    robot = data.robot
    for _ in range(iterations):
        residual, jacobian = tip_residual_jacobian(data, q, target, anchor)
        if float(np.linalg.norm(residual)) <= tolerance:
            return q, float(np.linalg.norm(residual))
        step = -jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damping * np.eye(5), residual)
        q = np.clip(q + step, robot.lower, robot.upper)
    return q, float(np.linalg.norm(tip_residual_jacobian(data, q, target, anchor)[0]))


def descend_to_tip(
    data: RobotData,
    seed: np.ndarray,
    target: np.ndarray,
    point: np.ndarray,
    *,
    tolerance: float,
    max_iterations: int,
) -> tuple[np.ndarray, float]:
    """Damped least squares from `seed` towards the tip at `target` with the axis through `point`,
    staying near the seed in the task's null space. Returns the configuration and its error [m]."""
    robot = data.robot
    q = anchor = np.clip(seed, robot.lower, robot.upper)
    error = math.inf
    for _ in range(max_iterations):
        residual, jacobian = tip_residual_jacobian(data, q, target, point)
        error = float(np.linalg.norm(residual))
        if error <= tolerance:
            break
        pseudo_inverse = jacobian.T @ np.linalg.inv(jacobian @ jacobian.T + 1e-6 * np.eye(5))
        step = _capped(-pseudo_inverse @ residual, MAX_TASK_STEP)
        # The task leaves 2 of 7 joints free: spend them on staying near the seed, or least-squares
        # steps drift along the redundancy into far-off, limit-hugging postures. Close to the
        # target plain Newton steps finish (a null-space step moves the task at second order).
        if error > NULL_SPACE_UNTIL:
            null_space = np.eye(robot.nq) - pseudo_inverse @ jacobian
            step += _capped(null_space @ (NULL_SPACE_GAIN * (anchor - q)), MAX_NULL_STEP)
        q = np.clip(q + step, robot.lower, robot.upper)
    return q, error


def solve_tip_ik(
    checker: ValidityChecker,
    target,
    seeds,
    rng: np.random.Generator,
    *,
    random_restarts: int = 30,
    tolerance: float = 1e-6,
    max_iterations: int = 50,
) -> TipIkResult:
    """From each seed (then random restarts) until the tip is within `tolerance` of the target with
    the axis through the port; the first such configuration that passes every check wins. Seeds
    first: the closest solution to the current configuration is the natural one."""
    robot, point = checker.robot, checker.constraint.point
    target = np.asarray(target, dtype=float)
    reach = float(np.linalg.norm(target - point))
    if reach >= robot.tool_length:
        return TipIkResult(
            None,
            reach,
            None,
            f"goal_tip is {reach:.3f} m from the port; the needle is only "
            f"{robot.tool_length:.3f} m long",
        )
    data = RobotData(robot)
    best_error, best_report = math.inf, None
    candidates = [np.asarray(s, dtype=float) for s in seeds]
    candidates += [rng.uniform(robot.lower, robot.upper) for _ in range(random_restarts)]
    for seed in candidates:
        q, error = descend_to_tip(
            data, seed, target, point, tolerance=tolerance, max_iterations=max_iterations
        )
        best_error = min(best_error, error)
        if error <= tolerance:
            report = checker.check(q)
            if report.ok:
                return TipIkResult(q, error, report)
            best_report = best_report or report
    if best_report is not None:
        return TipIkResult(
            None,
            best_error,
            best_report,
            "every configuration with the tip at the target "
            f"fails a check, e.g. {best_report.message()}",
        )
    return TipIkResult(
        None,
        best_error,
        None,
        "no configuration puts the tip at the target with the axis "
        f"through the port (closest: {best_error * 1e3:.1f} mm off)",
    )

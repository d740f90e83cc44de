"""The one request validator: the fields that PlanPath and PlanInsertion share, checked once, zero
/ empty turned into the node's defaults, every failure a PlanError with its ErrorCode and a message
naming the field and the value."""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from .robot import RobotModel
from .settings import PLANNER_NAMES


class ErrorCode(IntEnum):
    """Same numbers as the response constants of rcm_msgs/srv/PlanPath and PlanInsertion."""

    SUCCESS = 0
    INVALID_REQUEST = 1
    INVALID_START = 2
    INVALID_GOAL = 3
    UNKNOWN_PLANNER = 4
    NO_SOLUTION = 5
    NO_JOINT_STATE = 6
    EXECUTION_FAILED = 7
    PORT_UNREACHABLE = 8  # PlanInsertion only


class PlanError(Exception):
    def __init__(self, code: ErrorCode, message: str):
        super().__init__(message)
        self.code = code


# Requests beyond these are mistakes, not wishes.
MAX_ITERATIONS = 1_000_000
MAX_STEP = 1.0  # rad
MAX_GOAL_TOLERANCE = 1.0  # rad
MAX_TIME_LIMIT = 600.0  # s
BASE_AXIS_CLEARANCE = (
    0.15  # m: a port this close to the base axis below the shoulder is inside the robot
)


def limit_violation(robot: RobotModel, q: np.ndarray) -> str:
    for name, value, low, high in zip(robot.joint_names, q, robot.lower, robot.upper):
        if not low <= value <= high:
            return (
                f"{name} = {value:.4f} rad ({math.degrees(value):.1f} deg) is outside "
                f"[{low:.4f}, {high:.4f}] rad"
            )
    return ""


def port_in_base(robot: RobotModel, point: np.ndarray) -> str:
    """Why an RCM port point lies inside the robot's base (the link-0 capsule, or the column the
    first joint sweeps below the shoulder), or "" when it does not."""
    for capsule in robot.capsules:
        if capsule.joint != 0:
            continue
        a, b = capsule.ends
        axis = b - a
        along = min(max(float((point - a) @ axis / (axis @ axis)), 0.0), 1.0)
        off = point - (a + along * axis)
        distance = math.sqrt(float(off @ off))
        if distance < capsule.radius:
            return (
                f"rcm.point {np.round(point, 4).tolist()} m is inside the robot base "
                f"({capsule.name} "
                f"capsule: {distance:.3f} m from its axis, radius {capsule.radius:.3f} m)"
            )
    shoulder = robot.shoulder_height
    radial = float(math.hypot(point[0], point[1]))
    if point[2] < shoulder and radial < BASE_AXIS_CLEARANCE:
        return (
            f"rcm.point {np.round(point, 4).tolist()} m is inside the robot base: "
            f"{radial:.3f} m from "
            f"the base axis (minimum {BASE_AXIS_CLEARANCE:g} m below the shoulder at z = "
            f"{shoulder:.3f} m)"
        )
    return ""


class RequestValidator:
    """Checks request fields against the robot; `joint_limits`: whether start and goal must lie
    within the joint limits (the joint_limits check is on)."""

    def __init__(self, robot: RobotModel, joint_limits: bool):
        self.robot, self.joint_limits = robot, joint_limits

    @staticmethod
    def planner(name: str, default: str) -> str:
        name = name or default
        if name not in PLANNER_NAMES:
            raise PlanError(
                ErrorCode.UNKNOWN_PLANNER,
                f"unknown planner {name!r}; known: {', '.join(PLANNER_NAMES)}",
            )
        return name

    def configuration(self, values, name: str, code: ErrorCode) -> np.ndarray:
        q = np.asarray(values, dtype=float).reshape(-1)
        if q.size != self.robot.nq:
            raise PlanError(
                code, f"{name} must have {self.robot.nq} joint angles (rad), got {q.size}"
            )
        if not np.all(np.isfinite(q)):
            raise PlanError(code, f"{name} must be finite, got {q.tolist()}")
        if self.joint_limits and (violation := limit_violation(self.robot, q)):
            raise PlanError(code, f"{name}: {violation}")
        return q

    def start(self, values) -> np.ndarray:
        if values is None:
            raise PlanError(ErrorCode.NO_JOINT_STATE, "no start given and no current joint state")
        return self.configuration(values, "start", ErrorCode.INVALID_START)

    def goal(self, values) -> np.ndarray | None:
        """The goal configuration, or None when none is given (empty)."""
        if values is None or len(values) == 0:
            return None
        return self.configuration(values, "goal", ErrorCode.INVALID_GOAL)

    @staticmethod
    def goal_tip(values) -> np.ndarray | None:
        if values is None:
            return None
        tip = np.asarray(values, dtype=float).reshape(-1)
        if tip.shape != (3,) or not np.all(np.isfinite(tip)):
            raise PlanError(
                ErrorCode.INVALID_GOAL,
                f"goal_tip must be 3 finite coordinates (m), got {tip.tolist()}",
            )
        return tip

    @staticmethod
    def positive(value: float, name: str, high: float, default: float) -> float:
        """value in (0, high], or the default for 0."""
        value = float(value)
        if value == 0.0:
            return default
        if not math.isfinite(value) or value < 0.0 or value > high:
            raise PlanError(
                ErrorCode.INVALID_REQUEST,
                f"{name} must be in (0, {high:g}] (0 = default), got {value}",
            )
        return value

    def time_limit(self, value: float, default: float) -> float:
        return self.positive(value, "time_limit", MAX_TIME_LIMIT, default)

    @staticmethod
    def max_iterations(value: int, default: int) -> tuple[int, bool]:
        """(iterations, given): a given count is a hard limit; the default one is not (the search
        goes on to its first solution, within the time limit)."""
        value = int(value)
        if value < 0 or value > MAX_ITERATIONS:
            raise PlanError(
                ErrorCode.INVALID_REQUEST,
                f"max_iterations must be in [0, {MAX_ITERATIONS}] (0 = default), got {value}",
            )
        return (value, True) if value else (default, False)

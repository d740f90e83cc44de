"""The planning service in plain Python: validate a request, search, post-process, time, measure.

`RcmPlanner.plan` is what planner_node serves and what the CLI and benchmark call offline.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from enum import IntEnum
from pathlib import Path

import numpy as np
import yaml

from .checks import NEEDLE_MODES, ValidityChecker
from .constraint import RcmConstraint, check_known_fields
from .ik import solve_tip_ik
from .metrics import PlanMetrics, path_metrics
from .obstacles import Obstacle, patient_body, port_violation
from .planners import PLANNERS, ConstrainedSpace, PlanningTask, SearchResult
from .postprocess import TimeParameterizationError, TimedTrajectory, densify, shortcut, time_parameterize
from .problem import Problem, load_problem
from .robot import RobotModel


def config_dir() -> Path:
    """rcm_planner's installed share/config directory (planner_node.yaml), or the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("rcm_planner")) / "config"
    except (ImportError, LookupError, OSError):   # not installed: a source checkout
        return Path(__file__).resolve().parents[2] / "config"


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
    PORT_UNREACHABLE = 8   # PlanInsertion only


class PlanError(Exception):
    def __init__(self, code: ErrorCode, message: str):
        super().__init__(message)
        self.code = code


# Requests beyond these are mistakes, not wishes.
MAX_ITERATIONS = 1_000_000
MAX_STEP = 1.0          # rad
MAX_GOAL_TOLERANCE = 1.0  # rad
MAX_TIME_LIMIT = 600.0  # s
# Shares of a request's time_limit (from its arrival): the search stops at the first, shortcutting at
# the second, leaving the rest for densifying and timing, so that the whole request keeps its limit.
SEARCH_SHARE = 0.75
SHORTCUT_SHARE = 0.85
BASE_AXIS_CLEARANCE = 0.15  # m: a port this close to the base axis below the shoulder is inside the robot


@dataclass(frozen=True)
class PlannerSettings:
    """Node-level defaults (config/planner_node.yaml)."""
    problem: str = "seed_strict"
    default_planner: str = "rrt_connect"
    time_limit: float = 5.0
    velocity_scale: float = 0.5
    acceleration_limit: float = 2.0
    trajectory_period: float = 0.02
    shortcut_attempts: int = 60
    densify_gap: float = 0.05
    # m: searches keep the RCM error (and the port crossing) this far inside the tolerance, so that
    # the servo's tracking error on top still keeps the executed motion within it.
    execution_margin: float = 0.0
    # Insertion / retraction (plan_insertion): defaults of the request fields, and the straight phase.
    approach_distance: float = 0.05     # m: tip stops this far outside the port before insertion
    insertion_depth: float = 0.10       # m: tip depth past the port
    insertion_speed: float = 0.005      # m/s: tip speed along the insertion axis
    insertion_acceleration: float = 0.02  # m/s^2 of the tip
    insertion_step: float = 0.001       # m of tip travel between solved configurations
    checks: dict = field(default_factory=dict)
    planners: dict = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | Path | None = None) -> "PlannerSettings":
        path = Path(path) if path else config_dir() / "planner_node.yaml"
        values = yaml.safe_load(path.read_text())["planner_node"]["ros__parameters"]
        return cls.from_dict(values)

    @classmethod
    def from_dict(cls, values: dict) -> "PlannerSettings":
        return cls(**check_known_fields(cls, values, "planner settings"))


@dataclass(frozen=True)
class PlanRequest:
    """Mirrors rcm_msgs/srv/PlanPath: zero / empty / None = default."""
    planner: str = ""
    start: np.ndarray | None = None
    goal: np.ndarray | None = None
    goal_tip: np.ndarray | None = None
    constraint: RcmConstraint | None = None
    max_iterations: int = 0
    step_size: float = 0.0
    goal_tolerance: float = 0.0
    time_limit: float = 0.0
    seed: int = 0


@dataclass
class PlanResult:
    success: bool
    code: ErrorCode
    message: str
    trajectory: TimedTrajectory | None = None
    metrics: PlanMetrics | None = None
    planner: str = ""
    goal: np.ndarray | None = None
    search: SearchResult | None = None
    search_time: float = math.nan      # s, the search alone (what OMPL's solve() measures)


def _configuration(values, name: str, code: ErrorCode, robot: RobotModel) -> np.ndarray:
    q = np.asarray(values, dtype=float).reshape(-1)
    if q.size != robot.nq:
        raise PlanError(code, f"{name} must have {robot.nq} joint angles (rad), got {q.size}")
    if not np.all(np.isfinite(q)):
        raise PlanError(code, f"{name} must be finite, got {q.tolist()}")
    return q


def _limit_violation(robot: RobotModel, q: np.ndarray) -> str:
    for name, value, low, high in zip(robot.joint_names, q, robot.lower, robot.upper):
        if not low <= value <= high:
            return (f"{name} = {value:.4f} rad ({math.degrees(value):.1f} deg) is outside "
                    f"[{low:.4f}, {high:.4f}] rad")
    return ""


def _base_violation(robot: RobotModel, point: np.ndarray) -> str:
    """Why an RCM port point lies inside the robot's base (the link-0 capsule, or the column the first
    joint sweeps below the shoulder), or "" when it does not."""
    for capsule in robot.capsules:
        if capsule.joint != 0:
            continue
        a, b = capsule.ends
        along = float(np.clip((point - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0))
        distance = float(np.linalg.norm(point - (a + along * (b - a))))
        if distance < capsule.radius:
            return (f"rcm.point {np.round(point, 4).tolist()} m is inside the robot base ({capsule.name} "
                    f"capsule: {distance:.3f} m from its axis, radius {capsule.radius:.3f} m)")
    shoulder = float((robot.model.jointPlacements[1] * robot.model.jointPlacements[2]).translation[2])
    radial = float(math.hypot(point[0], point[1]))
    if point[2] < shoulder and radial < BASE_AXIS_CLEARANCE:
        return (f"rcm.point {np.round(point, 4).tolist()} m is inside the robot base: {radial:.3f} m from "
                f"the base axis (minimum {BASE_AXIS_CLEARANCE:g} m below the shoulder at z = {shoulder:.3f} m)")
    return ""


def _bounded(value: float, name: str, high: float, default: float) -> float:
    value = float(value)
    if value == 0.0:
        return default
    if not math.isfinite(value) or value < 0.0 or value > high:
        raise PlanError(ErrorCode.INVALID_REQUEST, f"{name} must be in (0, {high:g}] (0 = default), got {value}")
    return value


class RcmPlanner:
    """Holds the robot, the default problem and settings; serves plan requests. Thread-safe: each
    request builds its own checker scratch data (the robot model is shared and immutable)."""

    def __init__(self, settings: PlannerSettings | None = None, robot: RobotModel | None = None):
        self.settings = settings or PlannerSettings.load()
        self.robot = robot or RobotModel()
        self.problem: Problem = load_problem(self.settings.problem)
        self.checks = replace(self.problem.checks, **self.settings.checks)
        if self.settings.default_planner not in PLANNERS:
            raise ValueError(f"default_planner {self.settings.default_planner!r} is not one of {sorted(PLANNERS)}")
        margin = self.settings.execution_margin
        if not 0.0 <= margin < self.problem.constraint.tolerance:
            raise ValueError(f"execution_margin must be in [0, the tolerance {self.problem.constraint.tolerance:g} m), "
                             f"got {margin}")
        self._default_checkers = {mode: self._checker(self.problem.constraint, mode) for mode in NEEDLE_MODES}
        self._default_search_checker = self._search_checker(self.problem.constraint)

    @property
    def default_constraint(self) -> RcmConstraint:
        return self.problem.constraint

    @property
    def patient(self) -> Obstacle | None:
        """The patient body of the scene (None when there is none or obstacles are off)."""
        return patient_body(self.problem.obstacles) if self.checks.obstacles else None

    def request_constraint(self, constraint: RcmConstraint | None) -> RcmConstraint:
        """A request's constraint (None = the default), checked against the robot and the scene: on a
        patient body, a zero outward normal means the body's surface normal at the port (and a zero
        max_tilt then the default constraint's)."""
        if constraint is None:
            return self.default_constraint
        if violation := _base_violation(self.robot, constraint.point):
            raise PlanError(ErrorCode.INVALID_REQUEST, violation)
        body = self.patient
        if body is not None:
            if not constraint.has_orientation:
                constraint = replace(constraint, outward_normal=body.surface_normal(constraint.point),
                                     max_tilt=constraint.max_tilt or self.default_constraint.max_tilt)
            if violation := port_violation(body, constraint):
                raise PlanError(ErrorCode.INVALID_REQUEST, violation)
        return constraint

    def checker(self, constraint: RcmConstraint | None = None, needle: str = "through_port") -> ValidityChecker:
        """The checks of the scene for `constraint` (None = the default) with the needle in the given
        mode (checks.NEEDLE_MODES)."""
        if constraint is None or constraint is self.default_constraint:
            return self._default_checkers[needle]
        return self._checker(constraint, needle)

    def _checker(self, constraint: RcmConstraint, needle: str = "through_port") -> ValidityChecker:
        return ValidityChecker(self.robot, constraint, replace(self.checks, needle=needle), self.problem.obstacles)

    def _search_checker(self, constraint: RcmConstraint) -> ValidityChecker:
        margin = self.settings.execution_margin
        if margin <= 0.0 or margin >= constraint.tolerance:
            return self._checker(constraint)
        return self._checker(replace(constraint, tolerance=constraint.tolerance - margin))

    def planner_settings(self, name: str) -> dict:
        merged = dict(self.problem.planner_settings) if name != "rrt_connect" else {}
        merged.update(self.settings.planners.get(name, {}))
        return merged

    def plan(self, request: PlanRequest) -> PlanResult:
        started = time.perf_counter()
        try:
            return self._plan(request, started)
        except PlanError as error:
            return PlanResult(False, error.code, str(error), metrics=PlanMetrics.of_failure(
                time.perf_counter() - started), planner=request.planner)

    def _plan(self, request: PlanRequest, started: float) -> PlanResult:
        robot = self.robot
        name = request.planner or self.settings.default_planner
        if name not in PLANNERS:
            raise PlanError(ErrorCode.UNKNOWN_PLANNER,
                            f"unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}")
        settings = self.planner_settings(name)
        constraint = self.request_constraint(request.constraint)
        checker = self.checker(constraint)
        if request.start is None:
            raise PlanError(ErrorCode.NO_JOINT_STATE, "no start given and no current joint state")
        start = _configuration(request.start, "start", ErrorCode.INVALID_START, robot)
        max_iterations = int(request.max_iterations) or int(settings.get("max_iterations", 300))
        if max_iterations > MAX_ITERATIONS:
            raise PlanError(ErrorCode.INVALID_REQUEST, f"max_iterations must be at most {MAX_ITERATIONS}, got {max_iterations}")
        step = _bounded(request.step_size, "step_size", MAX_STEP, float(settings.get("max_step", 0.15)))
        goal_tolerance = _bounded(request.goal_tolerance, "goal_tolerance", MAX_GOAL_TOLERANCE,
                                  self.problem.goal_tolerance)
        time_limit = _bounded(request.time_limit, "time_limit", MAX_TIME_LIMIT, self.settings.time_limit)

        if self.checks.joint_limits and (violation := _limit_violation(robot, start)):
            raise PlanError(ErrorCode.INVALID_START, f"start: {violation}")
        report = checker.check(start)
        if not report.ok:
            hint = ""
            if self.patient is not None and self._checker(constraint, "outside").check(start).ok:
                hint = " (the needle is outside the patient: insert it first with /rcm_planner/plan_insertion)"
            raise PlanError(ErrorCode.INVALID_START, f"start violates {report.message()}{hint}")
        goal = self._goal(request, checker, start, request.seed)
        # The execution margin applies when the start and goal allow it (a start measured 9.5 mm off the
        # port under a 10 mm tolerance does not): then the plan keeps the tolerance itself.
        search_checker = self._default_search_checker if request.constraint is None else \
            self._search_checker(constraint)
        if not (search_checker.is_valid(start) and search_checker.is_valid(goal)):
            search_checker = checker

        space = ConstrainedSpace(search_checker, projection=bool(settings.get("projection", name == "rrt_connect")))
        task = PlanningTask(start=start, goal=goal, goal_tolerance=goal_tolerance, max_iterations=max_iterations,
                            time_limit=time_limit, step_size=step, seed=request.seed)
        trajectory, search, search_time = self.search_and_time(name, space, task, settings, started)
        metrics = path_metrics(robot.create_data(), trajectory.positions, goal, constraint.point,
                               planning_time=time.perf_counter() - started, iterations=search.iterations,
                               nodes=search.nodes, time_to_first_solution=search.time_to_first_solution)
        message = (f"{name}: {len(trajectory.times)} points over {trajectory.duration:.2f} s, path "
                   f"{metrics.path_length:.3f} rad, max RCM error {metrics.max_rcm_error * 1e3:.3f} mm")
        return PlanResult(True, ErrorCode.SUCCESS, message, trajectory, metrics, name, goal, search, search_time)

    def search_and_time(self, name: str, space: ConstrainedSpace, task: PlanningTask, settings: dict,
                        started: float, what: str = "") -> tuple[TimedTrajectory, SearchResult, float]:
        """Search, shortcut, densify and time a path for `task` (its time_limit counts from `started`,
        shared as SEARCH_SHARE / SHORTCUT_SHARE). Returns the trajectory, the search and its time."""
        time_limit = task.time_limit
        search_limit = max(1e-6, SEARCH_SHARE * time_limit - (time.perf_counter() - started))
        planner = PLANNERS[name](space, replace(task, time_limit=search_limit), settings)
        search = planner.solve()
        search_time = time.perf_counter() - started
        what = f"{what}: " if what else ""
        if not search.solved:
            reason = "time_limit" if search.stopped_by == "time_limit" else "max_iterations"
            limit = f"{time_limit:g} s" if reason == "time_limit" else f"{task.max_iterations} iterations"
            raise PlanError(ErrorCode.NO_SOLUTION,
                            f"{what}{name} found no path within {reason} ({limit}); closest approach to the "
                            f"goal {search.best_distance:.4g} rad (goal_tolerance {task.goal_tolerance:g} rad)")
        step = planner.step
        path = shortcut(space, search.path, planner.rng, attempts=self.settings.shortcut_attempts, step=step,
                        deadline=started + SHORTCUT_SHARE * time_limit)
        path = densify(space, path, self.settings.densify_gap)
        try:
            trajectory = self.time_path(space, path)
        except TimeParameterizationError as error:
            raise PlanError(ErrorCode.NO_SOLUTION, f"{what}{name} found a path but timing it failed: {error}") from error
        return trajectory, search, search_time

    def time_path(self, space: ConstrainedSpace, path: np.ndarray, **tip_limits) -> TimedTrajectory:
        """time_parameterize with the node's velocity / acceleration limits and period."""
        robot = self.robot
        return time_parameterize(space, path, robot.velocity_limit * self.settings.velocity_scale,
                                 np.full(robot.nq, self.settings.acceleration_limit),
                                 self.settings.trajectory_period, **tip_limits)

    def _goal(self, request: PlanRequest, checker: ValidityChecker, start: np.ndarray, seed: int) -> np.ndarray:
        robot = self.robot
        if request.goal is not None and len(request.goal) > 0:
            goal = _configuration(request.goal, "goal", ErrorCode.INVALID_GOAL, robot)
            if self.checks.joint_limits and (violation := _limit_violation(robot, goal)):
                raise PlanError(ErrorCode.INVALID_GOAL, f"goal: {violation}")
            report = checker.check(goal)
            if not report.ok:
                raise PlanError(ErrorCode.INVALID_GOAL, f"goal violates {report.message()}")
            return goal
        if request.goal_tip is None:
            raise PlanError(ErrorCode.INVALID_GOAL, "give a goal (7 joint angles) or a goal_tip")
        tip = np.asarray(request.goal_tip, dtype=float).reshape(-1)
        if tip.shape != (3,) or not np.all(np.isfinite(tip)):
            raise PlanError(ErrorCode.INVALID_GOAL, f"goal_tip must be 3 finite coordinates (m), got {tip.tolist()}")
        constraint = checker.constraint
        if self.checks.safety_radius and constraint.safety_radius > 0.0:
            reach = float(np.linalg.norm(tip - constraint.point))
            if constraint.safety_radius < reach < robot.tool_length:   # beyond the needle: solve_tip_ik says so
                raise PlanError(ErrorCode.INVALID_GOAL,
                                f"goal_tip {np.round(tip, 4).tolist()} m is outside the safety sphere: "
                                f"{reach:.3f} m from the port (rcm.safety_radius {constraint.safety_radius:g} m)")
        result = solve_tip_ik(checker, tip, [start], np.random.default_rng(seed if seed else None))
        if result.q is None:
            raise PlanError(ErrorCode.INVALID_GOAL, f"goal_tip {np.round(tip, 4).tolist()} m: {result.reason}")
        return result.q

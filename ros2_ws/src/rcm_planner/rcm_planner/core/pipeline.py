"""The planning service in plain Python: validate a request, search, post-process, time, measure.

`RcmPlanner.plan` is what planner_node serves and what the CLI and benchmark call offline; the
insertion planner (insertion.py) builds on its checkers and `search_and_time`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from .backend import KernelBackend
from .checks import ValidityChecker
from .constraint import RcmConstraint
from .ik import solve_tip_ik
from .metrics import PlanMetrics, path_metrics
from .obstacles import Obstacle
from .port_checkers import PortCheckers
from .postprocess import (
    TimedTrajectory,
    TimeParameterizationError,
    densify,
    shortcut,
    time_parameterize,
)
from .problem import Problem, load_problem
from .requests import (
    MAX_GOAL_TOLERANCE,
    MAX_STEP,
    ErrorCode,
    PlanError,
    RequestValidator,
)
from .robot import RobotModel
from .search import PLANNER_CLASSES, PlanningTask, SearchResult
from .settings import PlannerSettings
from .space import ConstrainedSpace

# Shares of a request's time_limit (from its arrival): the search stops at the first, shortcutting
# at the second, leaving the rest for densifying and timing, so that the whole request keeps its
# limit.
SEARCH_SHARE = 0.75
SHORTCUT_SHARE = 0.85
ROUNDING = 1e-12  # rad: how far a trajectory's points may stray past a joint limit by rounding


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


# The parts of a request: "setup" (validation, the constraint's checkers, the start and goal
# checks), these, then "metrics".
PHASES = ("search", "shortcut", "densify", "timing")


@dataclass(frozen=True)
class Planned:
    """A path found and timed: the trajectory, the search, the search's time from the request's
    arrival [s] (what OMPL's solve() measures) and the seconds of each phase (PHASES)."""

    trajectory: TimedTrajectory
    search: SearchResult
    search_time: float
    phases: dict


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
    search_time: float = math.nan  # s, the search alone (what OMPL's solve() measures)
    phases: dict = field(
        default_factory=dict
    )  # s per phase: setup, search, shortcut, densify, timing, metrics


class RcmPlanner:
    """Holds the robot, the default problem and settings; serves plan requests. Thread-safe: the
    robot model is immutable, the checkers (one set per constraint, PortCheckers) keep scratch
    data per thread."""

    def __init__(self, settings: PlannerSettings | None = None, robot: RobotModel | None = None):
        self.settings = settings or PlannerSettings.load()
        self.robot = robot or RobotModel()
        self.problem: Problem = load_problem(self.settings.problem)
        self.checks = replace(self.problem.checks, **self.settings.checks)
        self.validator = RequestValidator(self.robot, self.checks.joint_limits)
        margin = self.settings.execution_margin
        if not 0.0 <= margin < self.problem.constraint.tolerance:
            raise ValueError(
                "execution_margin must be in [0, the tolerance "
                f"{self.problem.constraint.tolerance:g} m), "
                f"got {margin}"
            )
        self.ports = PortCheckers(
            self.robot, self.problem.constraint, self.checks, self.problem.obstacles, margin
        )
        self.kernel = KernelBackend(self) if self.settings.kernel == "native" else None

    @property
    def default_constraint(self) -> RcmConstraint:
        return self.problem.constraint

    @property
    def patient(self) -> Obstacle | None:
        """The patient body of the scene (None when there is none or obstacles are off)."""
        return self.ports.patient

    def request_constraint(self, constraint: RcmConstraint | None) -> RcmConstraint:
        """PortCheckers.resolve: a request's constraint checked against the robot and the scene."""
        return self.ports.resolve(constraint)

    def checker(
        self, constraint: RcmConstraint | None = None, needle: str = "through_port"
    ) -> ValidityChecker:
        """The checks of the scene for `constraint` (None = the default) with the needle in the
        given mode (checks.NEEDLE_MODES); built once per constraint value (PortCheckers)."""
        return self.ports.checker(constraint, needle)

    def plan(self, request: PlanRequest) -> PlanResult:
        started = time.perf_counter()
        try:
            return self._plan(request, started)
        except PlanError as error:
            return PlanResult(
                False,
                error.code,
                str(error),
                metrics=PlanMetrics.of_failure(time.perf_counter() - started),
                planner=request.planner,
            )

    def _task(
        self, request: PlanRequest, name: str, start: np.ndarray, goal: np.ndarray
    ) -> PlanningTask:
        """The search task of a request: its limits, or the planner's and the problem's
        defaults."""
        settings, validator = self.settings.planners[name], self.validator
        iterations, given = validator.max_iterations(
            request.max_iterations, settings.max_iterations
        )
        return PlanningTask(
            start=start,
            goal=goal,
            max_iterations=iterations,
            until_solved=not given,
            goal_tolerance=validator.positive(
                request.goal_tolerance,
                "goal_tolerance",
                MAX_GOAL_TOLERANCE,
                self.problem.goal_tolerance,
            ),
            time_limit=validator.time_limit(request.time_limit, self.settings.time_limit),
            step=validator.positive(request.step_size, "step_size", MAX_STEP, settings.max_step),
            seed=request.seed,
        )

    def _plan(self, request: PlanRequest, started: float) -> PlanResult:
        name = self.validator.planner(request.planner, self.settings.default_planner)
        constraint = self.request_constraint(request.constraint)
        checker = self.checker(constraint)
        start = self.validator.start(request.start)
        task = self._task(request, name, start, start)  # fields checked before the (slower) goal
        self._check_start(checker, constraint, start)
        goal = self._goal(request, checker, start)
        # The execution margin applies when the start and goal allow it (a start measured 9.5 mm
        # off the port under a 10 mm tolerance does not): then the plan keeps the tolerance itself.
        search_checker = self.ports.search(constraint)
        if not (self.is_valid(search_checker, start) and self.is_valid(search_checker, goal)):
            search_checker = checker
        space = ConstrainedSpace(
            search_checker, projection=self.settings.planners[name].projection
        )
        setup = time.perf_counter() - started  # validation, the constraint's checkers, start, goal
        planned = self.search_and_time(name, space, replace(task, goal=goal), started)
        trajectory, search = planned.trajectory, planned.search
        mark = time.perf_counter()
        metrics = path_metrics(
            None if self.kernel else self.robot.create_data(),
            trajectory.positions,
            goal,
            constraint.point,
            figures=self.kernel.figures(checker) if self.kernel else None,
            planning_time=math.nan,
            iterations=search.iterations,
            nodes=search.nodes,
            time_to_first_solution=search.time_to_first_solution,
            search=search,
        )
        phases = {"setup": setup, **planned.phases, "metrics": time.perf_counter() - mark}
        metrics = replace(
            metrics, planning_time=time.perf_counter() - started
        )  # the whole request
        message = (
            f"{name}: {len(trajectory.times)} points over {trajectory.duration:.2f} s, "
            "path "
            f"{metrics.path_length:.3f} rad, max RCM error "
            f"{metrics.max_rcm_error * 1e3:.3f} mm"
        )
        return PlanResult(
            True,
            ErrorCode.SUCCESS,
            message,
            trajectory,
            metrics,
            name,
            goal,
            search,
            planned.search_time,
            phases,
        )

    def is_valid(self, checker: ValidityChecker, q) -> bool:
        """checker.is_valid, in the kernel when there is one (the Python report only on
        failure)."""
        return (self.kernel.checker(checker) if self.kernel else checker).is_valid(q)

    def _check_start(
        self, checker: ValidityChecker, constraint: RcmConstraint, start: np.ndarray
    ) -> None:
        report = None if self.is_valid(checker, start) else checker.check(start)
        if report is not None and not report.ok:  # the reference decides a verdict at a limit
            hint = ""
            if self.patient is not None and self.checker(constraint, "outside").check(start).ok:
                hint = (
                    " (the needle is outside the patient: insert it first with "
                    "/rcm_planner/plan_insertion)"
                )
            raise PlanError(ErrorCode.INVALID_START, f"start violates {report.message()}{hint}")

    def search_and_time(
        self,
        name: str,
        space: ConstrainedSpace,
        task: PlanningTask,
        started: float,
        what: str = "",
    ) -> Planned:
        """Search, shortcut, densify and time a path for `task` (its time_limit counts from
        `started`, shared as SEARCH_SHARE / SHORTCUT_SHARE). The compiled kernel does it all,
        unless settings.kernel is python."""
        if self.kernel is not None:
            planned = self.kernel.search_and_time(name, space, task, started, what)
            return replace(planned, trajectory=self._within_limits(planned.trajectory))
        time_limit, marks = task.time_limit, [time.perf_counter()]
        search_limit = max(1e-6, SEARCH_SHARE * time_limit - (marks[0] - started))
        search = PLANNER_CLASSES[name](
            space, replace(task, time_limit=search_limit), self.settings.planners[name]
        ).solve()
        marks.append(time.perf_counter())
        what = f"{what}: " if what else ""
        if not search.solved:
            raise PlanError(
                ErrorCode.NO_SOLUTION, what + search.why_unsolved(name, task, time_limit)
            )
        path = shortcut(
            space,
            search.path,
            np.random.default_rng(task.seed if task.seed else None),
            attempts=self.settings.shortcut_attempts,
            step=task.step,
            deadline=started + SHORTCUT_SHARE * time_limit,
        )
        marks.append(time.perf_counter())
        path = densify(space, path, self.settings.densify_gap)
        marks.append(time.perf_counter())
        try:
            trajectory = self.time_path(space, path)
        except TimeParameterizationError as error:
            raise PlanError(
                ErrorCode.NO_SOLUTION, f"{what}{name} found a path but timing it failed: {error}"
            ) from error
        marks.append(time.perf_counter())
        phases = dict(zip(PHASES, np.diff(marks)))
        return Planned(trajectory, search, marks[1] - started, phases)

    def time_path(
        self, space: ConstrainedSpace, path: np.ndarray, **tip_limits
    ) -> TimedTrajectory:
        """time_parameterize with the node's velocity / acceleration limits and period."""
        if self.kernel is not None:
            return self._within_limits(self.kernel.time_path(space.checker, path, **tip_limits))
        robot = self.robot
        trajectory = time_parameterize(
            space,
            path,
            robot.velocity_limit * self.settings.velocity_scale,
            np.full(robot.nq, self.settings.acceleration_limit),
            self.settings.trajectory_period,
            **tip_limits,
        )
        return self._within_limits(trajectory)

    def _within_limits(self, trajectory: TimedTrajectory) -> TimedTrajectory:
        """The trajectory without its points' rounding past a joint limit: a path resting on a
        limit (IK clips to it) samples to points 1e-16 rad beyond it, and the simulator refuses
        every point beyond a limit. Anything larger is left as it is, for the checks to find."""
        positions = trajectory.positions
        clipped = np.clip(positions, self.robot.lower, self.robot.upper)
        if np.max(np.abs(clipped - positions), initial=0.0) > ROUNDING:
            return trajectory
        return replace(trajectory, positions=clipped)

    def _goal(
        self, request: PlanRequest, checker: ValidityChecker, start: np.ndarray
    ) -> np.ndarray:
        goal = self.validator.goal(request.goal)
        if goal is not None:
            report = None if self.is_valid(checker, goal) else checker.check(goal)
            if report is not None and not report.ok:
                raise PlanError(ErrorCode.INVALID_GOAL, f"goal violates {report.message()}")
            return goal
        tip = self.validator.goal_tip(request.goal_tip)
        if tip is None:
            raise PlanError(ErrorCode.INVALID_GOAL, "give a goal (7 joint angles) or a goal_tip")
        constraint, robot = checker.constraint, self.robot
        if self.checks.safety_radius and constraint.safety_radius > 0.0:
            reach = float(np.linalg.norm(tip - constraint.point))
            if (
                constraint.safety_radius < reach < robot.tool_length
            ):  # beyond the needle: solve_tip_ik says so
                raise PlanError(
                    ErrorCode.INVALID_GOAL,
                    f"goal_tip {np.round(tip, 4).tolist()} m is outside the safety "
                    "sphere: "
                    f"{reach:.3f} m from the port (rcm.safety_radius "
                    f"{constraint.safety_radius:g} m)",
                )
        result = solve_tip_ik(
            checker, tip, [start], np.random.default_rng(request.seed if request.seed else None)
        )
        if result.q is None:
            raise PlanError(
                ErrorCode.INVALID_GOAL, f"goal_tip {np.round(tip, 4).tolist()} m: {result.reason}"
            )
        return result.q

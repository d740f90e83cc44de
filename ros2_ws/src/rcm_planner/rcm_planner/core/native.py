"""The compiled planning kernel (package rcm_kernel, C++17) behind the reference's interfaces.

Checks: `NativeChecker.from_checker(checker)`. Planning: `search`, `shortcut`, `densify`,
`time_parameterize`, `max_rcm_error`, `insertion_line` and `plan_path` (search + shortcut + densify +
timing, what RcmPlanner.search_and_time does), each taking NativeCheckers where the reference takes
a ValidityChecker or ConstrainedSpace, and returning the reference's types.

`NativeChecker.from_checker(checker)` copies a ValidityChecker's public description (robot, constraint,
settings, rows, pairs, obstacles, patient, min_edge_step) into an immutable rcm_kernel.Checker, which
evaluates the same check rows and pairs, in the same order, with the same certified edge check.
Failure reports are built by the Python checker itself (`checker.check(q)`), so texts cannot drift.
The kernel releases the GIL in every call that works: one NativeChecker may serve many threads.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import rcm_kernel

from .check_rows import ROW_INDEX
from .checks import EdgeReport, ValidityChecker
from .metrics import DENSE_RESOLUTION
from .planners import PLANNERS, PlanningTask, SearchResult
from .postprocess import TimeParameterizationError, TimedTrajectory
from .projection import ProjectionResult
from .robot import RobotModel

SHAPE_KINDS = {"sphere": 0, "box": 1, "capsule": 2, "ellipsoid": 3}
EDGE_OK, START_FAILED, EDGE_FAILED, NOT_CERTIFIED, JOINT_LIMITS, END_INVALID = range(6)


def native_model(robot: RobotModel) -> rcm_kernel.Model:
    """The kernel's copy of the robot: joint placements and axes, limits, tool frames, capsules."""
    model = robot.model
    for frame in (robot.flange_frame, robot.tip_frame):
        if model.frames[frame].parentJoint != robot.nq:
            raise ValueError("the kernel needs the tool frames on the last joint")
    placements = [model.jointPlacements[j] for j in range(1, model.njoints)]
    flange = model.frames[robot.flange_frame].placement
    capsules = robot.capsules
    return rcm_kernel.Model(
        joint_rotations=np.array([p.rotation for p in placements]),
        joint_translations=np.array([p.translation for p in placements]),
        axes=np.array(robot.axes, dtype=float), lower=robot.lower, upper=robot.upper,
        flange_rotation=np.array(flange.rotation), flange_translation=np.array(flange.translation),
        tip_translation=np.array(model.frames[robot.tip_frame].placement.translation),
        capsule_joints=[c.joint for c in capsules],
        capsule_rotations=np.array([c.placement.rotation for c in capsules]).reshape(-1, 3, 3),
        capsule_translations=np.array([c.placement.translation for c in capsules]).reshape(-1, 3),
        capsule_sizes=np.array([(c.half_length, c.radius) for c in capsules]).reshape(-1, 2),
        tool_length=robot.tool_length)


def _shape_sizes(obstacle) -> tuple[float, float, float]:
    if obstacle.kind == "sphere":
        return obstacle.radius, 0.0, 0.0
    if obstacle.kind == "box":
        return tuple(np.asarray(obstacle.size, dtype=float) / 2)
    if obstacle.kind == "ellipsoid":
        return tuple(np.asarray(obstacle.radii, dtype=float))
    return obstacle.radius, float(np.linalg.norm(obstacle.b - obstacle.a)) / 2, 0.0


def _native_checker(checker: ValidityChecker, model: rcm_kernel.Model) -> rcm_kernel.Checker:
    c, settings, obstacles = checker.constraint, checker.settings, checker.obstacles
    rows, pairs = checker.rows, checker.pairs
    patient = next((k for k, o in enumerate(obstacles) if o is checker.patient), -1)
    return rcm_kernel.Checker(
        model, point=c.point, outward_normal=c.outward_normal, tolerance=c.tolerance,
        safety_radius=c.safety_radius, max_tilt=c.max_tilt,
        row_kinds=[ROW_INDEX[row.name] for row in rows], row_limits=[float(row.limit) for row in rows],
        row_weights=np.array([row.weights for row in rows]).reshape(-1, 7),
        pair_self=[int(p.kind == "self_collision") for p in pairs], pair_first=[p.first for p in pairs],
        pair_second=[p.second for p in pairs],
        pair_weights=np.array([p.weights for p in pairs]).reshape(-1, 7),
        shape_kinds=[SHAPE_KINDS[o.kind] for o in obstacles],
        shape_rotations=np.array([o.rotation for o in obstacles]).reshape(-1, 3, 3),
        shape_translations=np.array([o.position for o in obstacles]).reshape(-1, 3),
        shape_sizes=np.array([_shape_sizes(o) for o in obstacles]).reshape(-1, 3),
        patient=patient, joint_limits=settings.joint_limits, nodes_only=settings.edges == "nodes_only",
        min_edge_step=checker.min_edge_step)


class NativeChecker:
    """A ValidityChecker's checks in the kernel. Same inputs, same answers, same errors."""

    def __init__(self, checker: ValidityChecker, native: rcm_kernel.Checker):
        self.checker = checker
        self.native = native
        self.robot, self.constraint = checker.robot, checker.constraint

    @classmethod
    def from_checker(cls, checker: ValidityChecker) -> "NativeChecker":
        return cls(checker, _native_checker(checker, native_model(checker.robot)))

    def _q(self, q) -> np.ndarray:
        # The reference's own validation: the same ValueError texts (shape, finiteness).
        return np.ascontiguousarray(self.checker._validate_shape(q))

    def measure(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Values and margins of every row, then every pair (as ValidityChecker._measure)."""
        return self.native.measure(self._q(q))

    def is_valid(self, q) -> bool:
        return self.native.is_valid(self._q(q))

    def is_valid_many(self, configurations) -> np.ndarray:
        qs = np.asarray(configurations, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != self.robot.nq:
            raise ValueError(f"configurations must have shape (n, {self.robot.nq}), got {qs.shape}")
        if not np.all(np.isfinite(qs)):
            raise ValueError("configurations must be finite")
        return self.native.is_valid_many(np.ascontiguousarray(qs)).astype(bool)

    def check_edge(self, q0, q1) -> EdgeReport:
        q0, q1 = self._q(q0), self._q(q1)
        ok, samples, fraction, status = self.native.check_edge(q0, q1)
        if ok:
            return EdgeReport(True, samples, fraction)
        check = self.checker.check
        if status == END_INVALID:
            return EdgeReport(False, samples, fraction, check(q1), "end configuration invalid")
        if status == JOINT_LIMITS:
            bad = q0 if not self.robot.within_limits(q0) else q1
            return EdgeReport(False, samples, fraction, check(bad), "joint limits")
        at = q0 + fraction * (q1 - q0)
        if status == START_FAILED:
            return EdgeReport(False, samples, fraction, check(q0), "check failed at the start")
        if status == EDGE_FAILED:
            return EdgeReport(False, samples, fraction, check(at), "check failed on the edge")
        return EdgeReport(False, samples, fraction, check(at),
                          f"edge not certified: near {fraction:.1%} of its length it runs closer to a "
                          "check's limit than the certified resolution")

    def rcm_residual_jacobian(self, q) -> tuple[np.ndarray, np.ndarray]:
        return rcm_kernel.rcm_residual_jacobian(self.native, self._q(q))

    def project(self, q, *, tolerance: float = 1e-9, max_iterations: int = 30, damping: float = 1e-6,
                max_step: float = 0.5) -> ProjectionResult:
        """project_to_rcm in the kernel (onto this checker's constraint point)."""
        q, residual, iterations, converged = rcm_kernel.project(
            self.native, self._q(q), tolerance, max_iterations, damping, max_step)
        return ProjectionResult(q, residual, iterations, converged)

    def track_tip(self, q, target, anchor, *, tolerance: float, iterations: int,
                  damping: float = 1e-10) -> tuple[np.ndarray, float]:
        """ik.track_tip in the kernel."""
        return rcm_kernel.track_tip(self.native, self._q(q), _point(target, "target"),
                                    _point(anchor, "anchor"), tolerance, iterations, damping)


def _point(value, name: str) -> np.ndarray:
    point = np.asarray(value, dtype=float).reshape(-1)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise ValueError(f"{name} must be 3 finite coordinates (m), got {point.tolist()}")
    return point


# -- planning loops and post-processing ---------------------------------------------------------
@dataclass
class NativeSearch(SearchResult):
    """A SearchResult with the iteration of the first solution (-1 = none)."""
    first_solution_iteration: int = -1


def planner_step(name: str, task: PlanningTask, settings: dict) -> float:
    """The planner's step [rad] as the reference's Planner chooses it."""
    return task.step_size or float(settings.get("max_step", PLANNERS[name].default_step))


def search(checker: NativeChecker, name: str, task: PlanningTask, settings: dict | None = None,
           random: rcm_kernel.Random | None = None) -> NativeSearch:
    """PLANNERS[name](space, task, settings).solve() in the kernel. The seed planners go on past
    max_iterations until their first solution or the time limit (the star planners then stop at
    max(max_iterations, the first solution's iteration)). `random`: the request's generator."""
    settings = dict(settings or {})
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; known: {', '.join(sorted(PLANNERS))}")
    random = random or rcm_kernel.Random(task.seed)
    found = rcm_kernel.search(
        checker.native, name, checker._q(task.start), checker._q(task.goal), task.goal_tolerance,
        task.max_iterations, task.time_limit, planner_step(name, task, settings),
        bool(settings.get("projection", name == "rrt_connect")), random,
        float(settings.get("goal_bias", 0.7)), float(settings.get("extend_fraction", 0.05)),
        float(settings.get("neighbourhood_radius", 0.03)))
    first = found["time_to_first_solution"]
    return NativeSearch(found["path"], found["iterations"], found["nodes"], found["best_distance"],
                        first if first >= 0 else math.nan, found["stopped_by"],
                        found["first_solution_iteration"])


def walk(checker: NativeChecker, q_from, q_to, step: float, *, projection: bool) -> np.ndarray:
    """ConstrainedSpace.walk's configurations, as an (n, 7) array."""
    return rcm_kernel.walk(checker.native, projection, checker._q(q_from), checker._q(q_to), step)


def shortcut(checker: NativeChecker, path, random: rcm_kernel.Random, *, projection: bool, step: float,
             attempts: int, max_failures: int = -1, time_limit: float = math.inf) -> np.ndarray:
    """postprocess.shortcut in the kernel, with its budget: at most `attempts` tries, `max_failures`
    in a row without a gain (-1 = twice the waypoints, as the reference) and `time_limit` s."""
    return _shortcut(checker, path, random, projection, step, attempts, max_failures, time_limit)[0]


def _shortcut(checker, path, random, projection, step, attempts, max_failures, time_limit):
    return rcm_kernel.shortcut(checker.native, projection, _path(path), random, step, attempts, max_failures,
                               min(time_limit, 1e300))


def densify(checker: NativeChecker, path, max_gap: float, *, projection: bool) -> np.ndarray:
    return rcm_kernel.densify(checker.native, projection, _path(path), max_gap)


@dataclass(frozen=True)
class LineCheck:
    """The insertion line's checks (insertion._LineChecker): through_port once the tip is more
    than `threshold` m past `anchor` along `axis`, on_axis always."""
    on_axis: NativeChecker
    through_port: NativeChecker
    anchor: np.ndarray
    axis: np.ndarray
    threshold: float


def time_parameterize(checker: NativeChecker | LineCheck, path, velocity_limit, acceleration_limit,
                      period: float, *, tip_speed: float = 0.0,
                      tip_acceleration: float = 0.05) -> TimedTrajectory:
    """postprocess.time_parameterize in the kernel (its own TOPP-RA on the same clamped spline by
    arc length, the same certification of the sampled edges and the same fallbacks)."""
    line = checker if isinstance(checker, LineCheck) else None
    first = line.on_axis if line else checker
    try:
        times, positions, velocities = rcm_kernel.time_parameterize(
            first.native, _path(path), np.asarray(velocity_limit, dtype=float),
            np.asarray(acceleration_limit, dtype=float), period, tip_speed, tip_acceleration,
            line.through_port.native if line else None, _point(line.anchor, "anchor") if line else None,
            _point(line.axis, "axis") if line else None, line.threshold if line else 0.0)
    except RuntimeError as error:
        raise TimeParameterizationError(str(error)) from error
    return TimedTrajectory(times, positions, velocities)


def max_rcm_error(checker: NativeChecker, path, point, resolution: float = DENSE_RESOLUTION) -> float:
    """metrics.max_rcm_error in the kernel."""
    weights = checker.robot.tool_motion_weights("segment")
    return rcm_kernel.max_rcm_error(checker.native, _path(path), _point(point, "point"), weights, resolution)


LINE_FAILURES = {1: "tracking", 2: "configuration", 3: "edge"}


@dataclass(frozen=True)
class LineResult:
    path: np.ndarray           # (n, 7): the start and every good configuration
    failure: str = ""          # "", "tracking", "configuration" or "edge"
    failed_step: int = 0       # 1-based step of the failure
    failed_q: np.ndarray | None = None
    residual: float = 0.0      # m, of a failed tracking


def insertion_line(line: LineCheck, q, s_from: float, s_to: float, step: float, *, tolerance: float = 1e-9,
                   iterations: int = 20) -> LineResult:
    """insertion._line's configurations (tip at anchor + s axis every `step` m, track_tip from the
    last, each configuration and edge checked by the line's checks). A failure is reported by
    where and what, for the caller's message (the reference's texts need its reports:
    line.on_axis.checker / line.through_port.checker .check(failed_q))."""
    path, failure, step_index, failed_q, residual = rcm_kernel.insertion_line(
        line.on_axis.native, line.through_port.native, line.on_axis._q(q), _point(line.anchor, "anchor"),
        _point(line.axis, "axis"), s_from, s_to, step, line.threshold, tolerance, iterations)
    if not failure:
        return LineResult(path)
    return LineResult(path, LINE_FAILURES[failure], step_index, failed_q, residual)


@dataclass(frozen=True)
class PathPlan:
    trajectory: TimedTrajectory
    search: NativeSearch
    phases: dict        # s spent in search / shortcut / densify / timing
    shortcut_attempts: int


def plan_path(checker: NativeChecker, name: str, task: PlanningTask, settings: dict, *, velocity_limit,
              acceleration_limit, period: float, shortcut_attempts: int = 60,
              densify_gap: float = 0.05) -> PathPlan:
    """RcmPlanner.search_and_time in the kernel: search, then shortcut on a budget that follows the
    search (at most about the search's time, and no more once attempts stop shortening), densify,
    time. Raises TimeParameterizationError; an unsolved search returns no trajectory (None)."""
    projection = bool(settings.get("projection", name == "rrt_connect"))
    random = rcm_kernel.Random(task.seed)
    started = time.perf_counter()
    found = search(checker, name, task, settings, random)
    phases = {"search": time.perf_counter() - started}
    if not found.solved:
        return PathPlan(None, found, phases, 0)
    step = planner_step(name, task, settings)
    mark = time.perf_counter()
    path, attempts, _ = _shortcut(checker, found.path, random, projection, step, shortcut_attempts, -1,
                                  max(phases["search"], SHORTCUT_MIN_TIME))
    phases["shortcut"] = time.perf_counter() - mark
    mark = time.perf_counter()
    path = densify(checker, path, densify_gap, projection=projection)
    phases["densify"] = time.perf_counter() - mark
    mark = time.perf_counter()
    trajectory = time_parameterize(checker, path, velocity_limit, acceleration_limit, period)
    phases["timing"] = time.perf_counter() - mark
    return PathPlan(trajectory, found, phases, attempts)


SHORTCUT_MIN_TIME = 2e-4   # s: a search that solves in microseconds still gets a few attempts


def _path(path) -> np.ndarray:
    path = np.ascontiguousarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 7 or len(path) == 0:
        raise ValueError(f"a path is an (n, 7) array of configurations with n >= 1, got shape {path.shape}")
    if not np.all(np.isfinite(path)):
        raise ValueError("path must be finite")
    return path

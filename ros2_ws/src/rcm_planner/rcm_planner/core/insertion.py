"""Insertion and retraction through the port: the hybrid plan from outside the body to under the RCM.

Insertion (one trajectory, three phases):
  approach    free-space planning (no RCM; the needle clears the body like every link) from the
              start to the approach pose: the needle on the insertion axis, its tip
              `approach_distance` outside the port
  insertion   the tip on a straight line along the axis to `insertion_depth` past the port: each
              configuration solved from the last one (tip on the line, axis through the port), timed
              at the slow tip speed
  rcm_motion  the plan service's planner under the RCM to goal / goal_tip, when one is given
The insertion axis is the port's inward normal, or tilted from it up to rcm.max_tilt when the normal
is not reachable.

Retraction (retract: true) reverses it: from a configuration with the needle through the port, out
along the needle's own axis until the tip is `approach_distance` outside (retraction), then free-space
to `goal`, when one is given (departure). When the arm cannot pull the needle out along its own axis
(reach, collisions), an RCM motion first turns it about the port to an insertion axis it can leave
along (rcm_motion, retraction, departure).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .checks import CheckReport, ValidityChecker
from .constraint import RcmConstraint, tool_geometry
from .ik import solve_tip_ik, track_tip
from .metrics import PlanMetrics, path_metrics
from .planners import PLANNERS, ConstrainedSpace, PlanningTask
from .planning import (ErrorCode, MAX_TIME_LIMIT, PlanError, PlanRequest, RcmPlanner, _bounded, _configuration,
                       _limit_violation)
from .postprocess import TimeParameterizationError, TimedTrajectory
from .robot import RobotData

MAX_APPROACH_DISTANCE = 0.5   # m
TILT_STEP = math.radians(15.0)  # rings of tilted insertion axes tried when the normal is not reachable
AZIMUTHS = 6                    # axes per ring
MAX_AXES = 25                   # insertion axes tried at most: the normal and four rings (to 60 deg)
APPROACH_RESTARTS = 8           # random IK restarts per axis, after the seeds (start, pose continuation)
LINE_TOLERANCE = 1e-9           # m: IK residual of every configuration on the insertion line
LINE_ITERATIONS = 20
FREE_SPACE_PLANNER = "rrt_connect"
CONTINUATION_STEPS = 20         # tool poses between the start's and the approach pose's (IK seed)


@dataclass(frozen=True)
class InsertionRequest:
    """Mirrors rcm_msgs/srv/PlanInsertion: zero / empty / None = default."""
    start: np.ndarray | None = None
    constraint: RcmConstraint | None = None
    approach_distance: float = 0.0
    insertion_depth: float = 0.0
    goal: np.ndarray | None = None
    goal_tip: np.ndarray | None = None
    planner: str = ""            # free-space phase (approach / departure)
    retract: bool = False
    seed: int = 0
    time_limit: float = 0.0


@dataclass
class InsertionResult:
    success: bool
    code: ErrorCode
    message: str
    trajectory: TimedTrajectory | None = None
    phase_names: list[str] = field(default_factory=list)
    phase_starts: list[float] = field(default_factory=list)   # s from the trajectory's start
    through_port: tuple[int, int] | None = None   # trajectory points [first, last) with the needle inserted
    metrics: PlanMetrics | None = None
    axis: np.ndarray | None = None                 # unit insertion direction (base -> tip)

    @property
    def port_crossing_time(self) -> float:
        """[s] When the tip passes the port: inward (insertion) or outward (retraction); -1 = never."""
        if self.trajectory is None or self.through_port is None or self.through_port[1] <= self.through_port[0]:
            return -1.0
        first, last = self.through_port
        times = self.trajectory.times
        if "retraction" in self.phase_names:
            return float(times[min(last, len(times) - 1)])
        return float(times[first])


class _LineChecker:
    """The checks of a straight insertion / retraction: everything but the needle's relation to the
    body on every edge (on_axis), and the RCM with the port checks once the tip is past the port
    (through_port). Quacks like a ValidityChecker for ConstrainedSpace and time_parameterize."""

    def __init__(self, on_axis: ValidityChecker, through_port: ValidityChecker, inside):
        self.on_axis, self.through_port, self.inside = on_axis, through_port, inside
        self.robot, self.constraint = on_axis.robot, on_axis.constraint

    def check_edge(self, q0, q1):
        report = self.on_axis.check_edge(q0, q1)
        if report.ok and self.inside(q0) and self.inside(q1):
            report = self.through_port.check_edge(q0, q1)
        return report

    def check(self, q) -> CheckReport:
        return (self.through_port if self.inside(q) else self.on_axis).check(q)


def _unit_perpendiculars(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    first = np.cross(axis, helper)
    first /= np.linalg.norm(first)
    return first, np.cross(axis, first)


def insertion_axes(constraint: RcmConstraint) -> list[np.ndarray]:
    """Candidate insertion directions (base -> tip): the inward normal first, then rings of tilted
    ones up to max_tilt (the half-space check alone allows no tilt here: a grazing needle is no
    insertion)."""
    inward = -constraint.outward_normal
    axes = [inward]
    first, second = _unit_perpendiculars(inward)
    tilt = TILT_STEP
    while tilt <= constraint.max_tilt + 1e-9 and len(axes) < MAX_AXES:
        for k in range(AZIMUTHS):
            turn = 2.0 * math.pi * (k + 0.5 * (round(tilt / TILT_STEP) % 2)) / AZIMUTHS
            axes.append(math.cos(tilt) * inward + math.sin(tilt) * (math.cos(turn) * first + math.sin(turn) * second))
        tilt += TILT_STEP
    return axes[:MAX_AXES]


class InsertionPlanner:
    """Plans insertion / retraction requests with the checks and settings of an RcmPlanner."""

    def __init__(self, planner: RcmPlanner):
        self.planner = planner
        self.robot = planner.robot
        self.settings = planner.settings

    def plan(self, request: InsertionRequest) -> InsertionResult:
        started = time.perf_counter()
        try:
            return self._plan(request, started)
        except PlanError as error:
            return InsertionResult(False, error.code, str(error),
                                   metrics=PlanMetrics.of_failure(time.perf_counter() - started))

    # -- request -------------------------------------------------------------------------------
    def _plan(self, request: InsertionRequest, started: float) -> InsertionResult:
        planner, robot, settings = self.planner, self.robot, self.settings
        constraint = planner.request_constraint(request.constraint)
        if not constraint.has_orientation:
            raise PlanError(ErrorCode.INVALID_REQUEST, "insertion needs the port's rcm.outward_normal (the "
                            "insertion axis is its inward direction); it is zero")
        approach = _bounded(request.approach_distance, "approach_distance", MAX_APPROACH_DISTANCE,
                            settings.approach_distance)
        depth = _bounded(request.insertion_depth, "insertion_depth", robot.tool_length, settings.insertion_depth)
        if planner.checks.safety_radius and 0.0 < constraint.safety_radius < depth:
            raise PlanError(ErrorCode.INVALID_REQUEST, f"insertion_depth {depth:g} m takes the tip out of the "
                            f"safety sphere (rcm.safety_radius {constraint.safety_radius:g} m)")
        time_limit = _bounded(request.time_limit, "time_limit", MAX_TIME_LIMIT, settings.time_limit)
        free_planner = request.planner or FREE_SPACE_PLANNER
        if free_planner not in PLANNERS:
            raise PlanError(ErrorCode.UNKNOWN_PLANNER,
                            f"unknown planner {free_planner!r}; known: {', '.join(sorted(PLANNERS))}")
        if request.start is None:
            raise PlanError(ErrorCode.NO_JOINT_STATE, "no start given and no current joint state")
        start = _configuration(request.start, "start", ErrorCode.INVALID_START, robot)
        if planner.checks.joint_limits and (violation := _limit_violation(robot, start)):
            raise PlanError(ErrorCode.INVALID_START, f"start: {violation}")
        goal = None
        if request.goal is not None and len(request.goal) > 0:
            goal = _configuration(request.goal, "goal", ErrorCode.INVALID_GOAL, robot)
        if request.retract and request.goal_tip is not None:
            raise PlanError(ErrorCode.INVALID_REQUEST, "goal_tip has no meaning for a retraction: give goal "
                            "(7 joint angles, needle outside the body) to move on to after it, or nothing")
        if request.goal_tip is not None and not np.all(np.isfinite(np.asarray(request.goal_tip, dtype=float))):
            raise PlanError(ErrorCode.INVALID_GOAL, f"goal_tip must be 3 finite coordinates (m), got "
                            f"{np.asarray(request.goal_tip, dtype=float).tolist()}")
        checkers = {mode: planner.checker(constraint, mode) for mode in ("through_port", "outside", "on_axis")}
        deadline = started + time_limit
        if request.retract:
            phases, axis = self._retraction(start, goal, constraint, checkers, approach, free_planner,
                                            request.seed, started, deadline)
        else:
            phases, axis = self._insertion(start, goal, request.goal_tip, constraint, checkers, approach, depth,
                                           free_planner, request.seed, started, deadline)
        return self._result(phases, axis, constraint, started)

    # -- phases --------------------------------------------------------------------------------
    def _insertion(self, start, goal, goal_tip, constraint, checkers, approach, depth, free_planner, seed,
                   started, deadline):
        outside = checkers["outside"]
        report = outside.check(start)
        if not report.ok:
            raise PlanError(ErrorCode.INVALID_START, self._start_outside_message(report, checkers, start))
        rng = np.random.default_rng(seed if seed else None)
        line, reasons, tilt = None, [], 0.0
        inward = -constraint.outward_normal
        for axis in insertion_axes(constraint):
            if reasons and time.perf_counter() > deadline:
                break
            tilt = max(tilt, math.acos(max(-1.0, min(1.0, float(axis @ inward)))))
            target = constraint.point - approach * axis
            seeds = [q for q in (self._pose_continuation(start, target, axis), start) if q is not None]
            ik = solve_tip_ik(outside, target, seeds, rng, random_restarts=APPROACH_RESTARTS)
            if ik.q is None:
                reasons.append(f"approach pose: {ik.reason}")
                continue
            try:
                line = self._line(ik.q, constraint.point, axis, -approach, depth, checkers)
                break
            except PlanError as error:
                reasons.append(f"insertion: {error}")
        if line is None:
            tried = f"{len(reasons)} insertion ax{'i' if len(reasons) == 1 else 'e'}s"
            raise PlanError(ErrorCode.PORT_UNREACHABLE,
                            f"port unreachable along {tried} tilted up to {math.degrees(tilt):.0f} deg from the "
                            f"inward normal (rcm.max_tilt {math.degrees(constraint.max_tilt):.0f} deg, "
                            f"approach_distance {approach:g} m, insertion_depth {depth:g} m); along the normal: "
                            f"{reasons[0]}")
        phases = [("approach", *self._free_motion(start, line[0], checkers, free_planner, seed, started,
                                                  deadline, "the approach pose")),
                  ("insertion", self._time_line(line, constraint.point, axis, checkers), None)]
        if goal is not None or goal_tip is not None:
            result = self.planner.plan(PlanRequest(start=line[-1], goal=goal, goal_tip=goal_tip,
                                                   constraint=constraint, seed=seed,
                                                   time_limit=max(1e-3, deadline - time.perf_counter())))
            if not result.success:
                raise PlanError(result.code, f"rcm_motion after the insertion: {result.message}")
            phases.append(("rcm_motion", result.trajectory, result.search))
        return phases, axis

    def _retraction(self, start, goal, constraint, checkers, approach, free_planner, seed, started, deadline):
        report = checkers["through_port"].check(start)
        if not report.ok:
            raise PlanError(ErrorCode.INVALID_START, f"a retraction starts with the needle through the port; the "
                            f"start violates {report.message()}")
        if goal is not None and not (report := checkers["outside"].check(goal)).ok:
            raise PlanError(ErrorCode.INVALID_GOAL, f"goal (after the retraction, needle outside) violates "
                            f"{report.message()}")
        base, tip = self.robot.create_data().tool(start)
        axis = (tip - base) / np.linalg.norm(tip - base)
        # Out along the needle's own axis: its point nearest the port stays where it is.
        anchor = base + float((constraint.point - base) @ axis) * axis
        inserted = float((tip - anchor) @ axis)
        phases = []
        try:
            line = self._line(start, anchor, axis, inserted, -approach, checkers)
        except PlanError as straight:
            # Along its own axis the needle cannot come out (the arm's reach, a collision): turn it about
            # the port first, under the RCM, to an axis it can leave along, as an insertion would enter.
            line, axis, motion = self._turn_for_retraction(start, constraint, checkers, inserted, approach, seed,
                                                           deadline, straight)
            anchor = constraint.point
            phases.append(("rcm_motion", motion.trajectory, motion.search))
        phases.append(("retraction", self._time_line(line, anchor, axis, checkers), None))
        if goal is not None:
            phases.append(("departure", *self._free_motion(line[-1], goal, checkers, free_planner, seed, started,
                                                           deadline, "the goal")))
        return phases, axis

    def _turn_for_retraction(self, start, constraint, checkers, depth, approach, seed, deadline, straight):
        """The first insertion axis (normal, then tilted rings) with a configuration at the needle's
        depth from which the needle comes out along it, and an RCM motion from the start to it."""
        rng = np.random.default_rng(seed if seed else None)
        for axis in insertion_axes(constraint):
            if time.perf_counter() > deadline:
                break
            ik = solve_tip_ik(checkers["through_port"], constraint.point + depth * axis, [start], rng,
                              random_restarts=APPROACH_RESTARTS)
            if ik.q is None:
                continue
            try:
                line = self._line(ik.q, constraint.point, axis, depth, -approach, checkers)
            except PlanError:
                continue
            motion = self.planner.plan(PlanRequest(start=start, goal=ik.q, constraint=constraint, seed=seed,
                                                   time_limit=max(1e-3, deadline - time.perf_counter())))
            if motion.success:
                return line, axis, motion
        raise PlanError(ErrorCode.NO_SOLUTION, f"the needle cannot come out along its axis ({straight}), nor "
                        f"along an axis within rcm.max_tilt of the inward normal it could turn to under the RCM")

    def _pose_continuation(self, start, tip_target, axis) -> np.ndarray | None:
        """An IK seed for the approach pose connected to the start: the tool pose moved in steps from
        the start's to the target's (tip on a straight line, axis turned about one fixed direction),
        each solved from the last. Random restarts land in far-off postures (flipped wrists)."""
        data = RobotData(self.robot)
        base, tip = data.tool(start)
        start_axis = (tip - base) / np.linalg.norm(tip - base)
        turn = np.cross(start_axis, axis)
        angle = math.atan2(float(np.linalg.norm(turn)), float(start_axis @ axis))
        turn = turn / np.linalg.norm(turn) if np.linalg.norm(turn) > 1e-12 else _unit_perpendiculars(axis)[0]
        q = np.asarray(start, dtype=float)
        for k in range(1, CONTINUATION_STEPS + 1):
            fraction = k / CONTINUATION_STEPS
            a = angle * fraction   # Rodrigues: start_axis turned by a about `turn`
            direction = (start_axis * math.cos(a) + np.cross(turn, start_axis) * math.sin(a) +
                         turn * float(turn @ start_axis) * (1.0 - math.cos(a)))
            target = tip + fraction * (tip_target - tip)
            q, residual = track_tip(data, q, target, target - 0.3 * direction, tolerance=1e-6,
                                    iterations=LINE_ITERATIONS, damping=1e-6)
            if residual > 1e-6:
                return None
        return q

    def _start_outside_message(self, report: CheckReport, checkers, start) -> str:
        if checkers["through_port"].check(start).ok:
            return ("the needle is already through the port at the start: plan under the RCM with "
                    "/rcm_planner/plan, or retract first (retract: true)")
        body, shaft = self.planner.patient, self.robot.shaft.name
        if body is not None and any(v.name == "obstacles" and v.detail == f"{body.name} / {shaft}"
                                    for v in report.failures):
            return (f"the needle is in the patient body {body.name!r} at the start, but not through the port: "
                    f"no approach from there ({report.message()})")
        return f"start (needle outside the body before the approach) violates {report.message()}"

    def _line(self, q, anchor, axis, s_from, s_to, checkers) -> np.ndarray:
        """Configurations with the tip at anchor + s * axis for s from s_from to s_to, every
        insertion_step m, the axis through `anchor`; each solved from the last and checked."""
        robot, step = self.robot, self.settings.insertion_step
        data = RobotData(robot)
        count = max(1, math.ceil(abs(s_to - s_from) / step))
        line_checker = self._line_checker(anchor, axis, checkers)
        path = [np.asarray(q, dtype=float)]
        for k in range(1, count + 1):
            s = s_from + (s_to - s_from) * k / count
            q = self._solve_on_line(data, path[-1], anchor + s * axis, anchor, s)
            report = line_checker.check(q)
            if not report.ok:
                raise PlanError(ErrorCode.NO_SOLUTION, f"at tip depth {s * 1e3:+.1f} mm past the port: "
                                f"{report.message()}")
            edge = line_checker.check_edge(path[-1], q)
            if not edge.ok:
                raise PlanError(ErrorCode.NO_SOLUTION, f"between tip depths "
                                f"{(s - (s_to - s_from) / count) * 1e3:+.1f} mm and {s * 1e3:+.1f} mm past the "
                                f"port: {edge.reason}: {edge.failure.message() if edge.failure else ''}")
            path.append(q)
        return np.array(path)

    def _solve_on_line(self, data, q, target, anchor, s) -> np.ndarray:
        robot = self.robot
        q, residual = track_tip(data, q, target, anchor, tolerance=LINE_TOLERANCE, iterations=LINE_ITERATIONS)
        if residual <= LINE_TOLERANCE:
            return q
        at_limit = [name for name, value, low, high in zip(robot.joint_names, q, robot.lower, robot.upper)
                    if value <= low or value >= high]
        why = f": {', '.join(at_limit)} at {'its limit' if len(at_limit) == 1 else 'their limits'}" if at_limit else ""
        raise PlanError(ErrorCode.NO_SOLUTION, f"at tip depth {s * 1e3:+.1f} mm past the port no configuration "
                        f"keeps the tip on the line (residual {residual * 1e3:.3g} mm){why}")

    def _line_checker(self, anchor, axis, checkers) -> _LineChecker:
        data = RobotData(self.robot)
        # Past the port by half a step: at the port itself the tip sits on the body's surface, where the
        # port checks have no margin left to certify an edge with.
        threshold = 0.5 * self.settings.insertion_step

        def inside(q) -> bool:
            return float((data.tool(q)[1] - anchor) @ axis) > threshold

        return _LineChecker(checkers["on_axis"], checkers["through_port"], inside)

    def _time_line(self, line, anchor, axis, checkers) -> TimedTrajectory:
        space = ConstrainedSpace(self._line_checker(anchor, axis, checkers), projection=False)
        try:
            return self.planner.time_path(space, line, tip_speed=self.settings.insertion_speed,
                                          tip_acceleration=self.settings.insertion_acceleration)
        except TimeParameterizationError as error:
            raise PlanError(ErrorCode.NO_SOLUTION, f"timing the straight needle motion failed: {error}") from error

    def _free_motion(self, start, goal, checkers, name, seed, started, deadline, what):
        """Collision-free joint-space motion with the needle outside the body (no RCM): the trajectory
        and its search (None when already there)."""
        if np.linalg.norm(goal - start) <= 1e-9:
            return TimedTrajectory(np.array([0.0]), start[None].copy(), np.zeros((1, start.size))), None
        planner = self.planner
        settings = {**planner.planner_settings(name), "projection": False}
        space = ConstrainedSpace(checkers["outside"], projection=False)
        task = PlanningTask(start=start, goal=goal, goal_tolerance=planner.problem.goal_tolerance,
                            max_iterations=int(settings.get("max_iterations", 300)),
                            time_limit=max(1e-3, deadline - started), seed=seed)
        trajectory, search, _ = planner.search_and_time(name, space, task, settings, started,
                                                        what=f"free space to {what}")
        return trajectory, search

    # -- result --------------------------------------------------------------------------------
    def _result(self, phases, axis, constraint, started) -> InsertionResult:
        names, starts, times, positions, velocities = [], [], [], [], []
        offset, first = 0.0, 0
        ranges = {}
        for name, piece, _ in phases:
            skip = 1 if positions else 0   # each phase starts where the last one ended
            names.append(name)
            starts.append(offset)
            times.append(piece.times[skip:] + offset)
            positions.append(piece.positions[skip:])
            velocities.append(piece.velocities[skip:])
            ranges[name] = (first - skip, first + len(positions[-1]))
            first += len(positions[-1])
            offset += piece.duration
        trajectory = TimedTrajectory(np.concatenate(times), np.vstack(positions), np.vstack(velocities))
        through_port = self._through_port(trajectory.positions, ranges, constraint)
        searches = [search for _, _, search in phases if search is not None]
        metrics = path_metrics(self.robot.create_data(), trajectory.positions, trajectory.positions[-1],
                               constraint.point, planning_time=time.perf_counter() - started,
                               iterations=sum(s.iterations for s in searches), nodes=sum(s.nodes for s in searches),
                               through_port=through_port)
        rcm = (f", max RCM error while inserted {metrics.max_rcm_error * 1e3:.3f} mm"
               if through_port[1] > through_port[0] else "")
        message = (f"{' -> '.join(names)}: {len(trajectory.times)} points over {trajectory.duration:.2f} s "
                   f"(phases start at {', '.join(f'{t:.2f}' for t in starts)} s){rcm}")
        return InsertionResult(True, ErrorCode.SUCCESS, message, trajectory, names, starts, through_port,
                               metrics, axis)

    def _through_port(self, positions, ranges, constraint) -> tuple[int, int]:
        """The points [first, last) with the needle through the port: from where the insertion's tip
        passes the port to the end, or from the start to where the retraction's tip leaves it."""
        data = self.robot.create_data()

        def past_port(i) -> bool:
            return tool_geometry(*data.tool(positions[i]), constraint.point).foot < 1.0

        if "insertion" in ranges:
            low, high = ranges["insertion"]
            return next((i for i in range(low, high) if past_port(i)), high), len(positions)
        low, high = ranges["retraction"]
        return 0, next((i for i in range(high - 1, low - 1, -1) if past_port(i)), low - 1) + 1


def body_entry_violation(on_axis: ValidityChecker, q, data: RobotData | None = None) -> str:
    """Why configuration q is not "outside the body, or inside it through the port only", or "".

    For measured motions (the simulator's joint states): every check but the needle's relation to
    the patient body (on_axis), then that relation by geometry: where the needle's axis enters the
    body must lie within the RCM tolerance of the port, and once the tip is past the port the axis
    must pass within the tolerance of it. `data`: scratch data to reuse over many configurations."""
    report = on_axis.check(q)
    if not report.ok:
        return report.message()
    constraint, body = on_axis.constraint, on_axis.patient
    base, tip = (data or on_axis.robot.create_data()).tool(np.asarray(q, dtype=float))
    if body is not None and (entry := body.entry(base, tip)) is not None:
        off = float(np.linalg.norm(entry - constraint.point))
        if off > constraint.tolerance:
            return (f"the needle enters the body {off * 1e3:.2f} mm from the port (tolerance "
                    f"{constraint.tolerance * 1e3:g} mm)")
    geometry = tool_geometry(base, tip, constraint.point)
    if geometry.foot < 1.0 and (body is None or body.depth_value(tip) < 1.0) and \
            geometry.rcm_distance > constraint.tolerance:
        return f"the tip is past the port with an RCM error of {geometry.rcm_distance * 1e3:.2f} mm"
    return ""

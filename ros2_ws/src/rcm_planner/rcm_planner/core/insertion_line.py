"""The straight needle motions of insertion and retraction: the configurations that keep the tip on
a line through the port (minimum-norm IK steps) and the checks of such a line. The insertion axis
search (axis_search.py) tries them; the phase planner (insertion.py) strings them together with
free-space motions.
"""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from . import native
from .checks import CheckReport, ValidityChecker
from .ik import track_tip
from .requests import ErrorCode, PlanError
from .robot import RobotData, RobotModel

LINE_TOLERANCE = 1e-9  # m: IK residual of every configuration on the insertion line
LINE_ITERATIONS = 20
CONTINUATION_STEPS = 20  # tool poses between the start's and the approach pose's (IK seed)


class LineChecker:
    """The checks of a straight insertion / retraction along `axis` through `anchor`: everything
    but the needle's relation to the body on every edge (on_axis), and the RCM with the port checks
    once the tip is more than `threshold` m past the anchor (through_port). Quacks like a
    ValidityChecker for ConstrainedSpace and time_parameterize; the kernel takes it as a
    LineCheck."""

    def __init__(
        self,
        on_axis: ValidityChecker,
        through_port: ValidityChecker,
        anchor,
        axis,
        threshold: float,
    ):
        self.on_axis, self.through_port = on_axis, through_port
        self.anchor, self.axis, self.threshold = (
            np.asarray(anchor, float),
            np.asarray(axis, float),
            threshold,
        )
        self.robot, self.constraint = on_axis.robot, on_axis.constraint
        self._data = RobotData(self.robot)

    def inside(self, q) -> bool:
        return float((self._data.tool(q)[1] - self.anchor) @ self.axis) > self.threshold

    def check_edge(self, q0, q1):
        report = self.on_axis.check_edge(q0, q1)
        if report.ok and self.inside(q0) and self.inside(q1):
            report = self.through_port.check_edge(q0, q1)
        return report

    def check(self, q) -> CheckReport:
        return (self.through_port if self.inside(q) else self.on_axis).check(q)


def unit_perpendiculars(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    first = np.cross(axis, helper)
    first /= np.linalg.norm(first)
    return first, np.cross(axis, first)


class StraightLines:
    """Lines of one request: `checkers` maps the needle modes (through_port, outside, on_axis) to
    the request's checkers; `step` [m] is the tip travel between solved configurations."""

    def __init__(self, robot: RobotModel, checkers: dict, step: float, kernel=None):
        """kernel: the planner's KernelBackend (None: the Python reference)."""
        self.robot, self.checkers, self.step, self.kernel = robot, checkers, step, kernel
        self._data = RobotData(robot)

    @cached_property
    def approach_checker(self):
        """The checks of an approach pose (needle outside), in the kernel when there is one."""
        outside = self.checkers["outside"]
        return outside if self.kernel is None else self.kernel.checker(outside)

    def track(self, q, target, anchor, *, tolerance: float, iterations: int, damping=1e-10):
        """ik.track_tip (the tip at target, the axis through anchor), in the kernel when there
        is one: (configuration, residual [m])."""
        if self.kernel is not None:
            return self.approach_checker.track_tip(
                q, target, anchor, tolerance=tolerance, iterations=iterations, damping=damping
            )
        return track_tip(
            self._data,
            q,
            target,
            anchor,
            tolerance=tolerance,
            iterations=iterations,
            damping=damping,
        )

    def pose_continuation(self, start, tip_target, axis) -> np.ndarray | None:
        """An IK seed for the approach pose connected to the start: the tool pose moved in steps
        from the start's to the target's (tip on a straight line, axis turned about one fixed
        direction), each solved from the last. Random restarts land in far-off postures (flipped
        wrists)."""
        base, tip = self._data.tool(start)
        start_axis = (tip - base) / np.linalg.norm(tip - base)
        turn = np.cross(start_axis, axis)
        angle = math.atan2(float(np.linalg.norm(turn)), float(start_axis @ axis))
        turn = (
            turn / np.linalg.norm(turn)
            if np.linalg.norm(turn) > 1e-12
            else unit_perpendiculars(axis)[0]
        )
        q = np.asarray(start, dtype=float)
        for k in range(1, CONTINUATION_STEPS + 1):
            fraction = k / CONTINUATION_STEPS
            a = angle * fraction  # Rodrigues: start_axis turned by a about `turn`
            direction = (
                start_axis * math.cos(a)
                + np.cross(turn, start_axis) * math.sin(a)
                + turn * float(turn @ start_axis) * (1.0 - math.cos(a))
            )
            target = tip + fraction * (tip_target - tip)
            q, residual = self.track(
                q,
                target,
                target - 0.3 * direction,
                tolerance=1e-6,
                iterations=LINE_ITERATIONS,
                damping=1e-6,
            )
            if residual > 1e-6:
                return None
        return q

    def line(self, q, anchor, axis, s_from, s_to) -> np.ndarray:
        """Configurations with the tip at anchor + s * axis for s from s_from to s_to, every
        insertion_step m, the axis through `anchor`; each solved from the last and checked (in
        the compiled kernel, unless there is none). Raises PlanError saying where and why not."""
        count = max(1, math.ceil(abs(s_to - s_from) / self.step))
        depths = s_from + (s_to - s_from) * np.arange(count + 1) / count
        checker = self.checker(anchor, axis)
        if self.kernel is not None:
            return self._kernel_line(checker, q, depths)
        data = RobotData(self.robot)
        path = [np.asarray(q, dtype=float)]
        for k in range(1, count + 1):
            q, residual = track_tip(
                data,
                path[-1],
                anchor + depths[k] * axis,
                anchor,
                tolerance=LINE_TOLERANCE,
                iterations=LINE_ITERATIONS,
            )
            if residual > LINE_TOLERANCE:
                raise self._off_line(q, depths[k], residual)
            self._check_step(checker, path[-1], q, depths[k - 1], depths[k])
            path.append(q)
        return np.array(path)

    def _kernel_line(self, checker: LineChecker, q, depths) -> np.ndarray:
        result = native.insertion_line(
            self.kernel.line_check(checker),
            q,
            depths[0],
            depths[-1],
            self.step,
            tolerance=LINE_TOLERANCE,
            iterations=LINE_ITERATIONS,
        )
        if not result.failure:
            return result.path
        k = result.failed_step
        if result.failure == "tracking":
            raise self._off_line(result.failed_q, depths[k], result.residual)
        self._check_step(checker, result.path[-1], result.failed_q, depths[k - 1], depths[k])
        raise AssertionError(
            f"the kernel's line failed ({result.failure}) where the reference passes"
        )

    @staticmethod
    def _check_step(checker: LineChecker, q_from, q, depth_from: float, depth: float) -> None:
        report = checker.check(q)
        if not report.ok:
            raise PlanError(
                ErrorCode.NO_SOLUTION,
                f"at tip depth {depth * 1e3:+.1f} mm past the port: {report.message()}",
            )
        edge = checker.check_edge(q_from, q)
        if not edge.ok:
            raise PlanError(
                ErrorCode.NO_SOLUTION,
                f"between tip depths {depth_from * 1e3:+.1f} mm and "
                f"{depth * 1e3:+.1f} mm past the port: {edge.reason}: "
                f"{edge.failure.message() if edge.failure else ''}",
            )

    def _off_line(self, q, depth: float, residual: float) -> PlanError:
        robot = self.robot
        at_limit = [
            name
            for name, value, low, high in zip(robot.joint_names, q, robot.lower, robot.upper)
            if value <= low or value >= high
        ]
        why = (
            f": {', '.join(at_limit)} at {'its limit' if len(at_limit) == 1 else 'their limits'}"
            if at_limit
            else ""
        )
        return PlanError(
            ErrorCode.NO_SOLUTION,
            f"at tip depth {depth * 1e3:+.1f} mm past the port no "
            f"configuration keeps the tip on the line (residual {residual * 1e3:.3g} mm){why}",
        )

    def checker(self, anchor, axis) -> LineChecker:
        # Past the port by half a step: at the port itself the tip sits on the body's surface,
        # where the port checks have no margin left to certify an edge with.
        return LineChecker(
            self.checkers["on_axis"], self.checkers["through_port"], anchor, axis, 0.5 * self.step
        )

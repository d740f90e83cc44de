"""The checkers of every constraint a planner meets, cached by value.

A request that brings its own port (the port is chosen per patient, per plan_insertion, per point
of the reachability map) used to pay for new checkers on every call. Here a constraint is resolved
(checked against the robot and the scene, its normal filled in) and its checkers are derived from
the default ones (`ValidityChecker.for_port`: the collision model is shared) once, then looked up:
two constraints are the same when their values are (`RcmConstraint.key`). The caches are bounded
(least recently used go first), so a map of thousands of ports keeps its memory.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

from .checks import NEEDLE_MODES, CheckSettings, ValidityChecker
from .constraint import ConstraintError, RcmConstraint
from .obstacles import Obstacle, patient_body
from .requests import ErrorCode, PlanError, port_in_base
from .robot import RobotModel

CACHE_SIZE = 256  # constraints (each with up to 3 needle modes and a search checker)


class PortCheckers:
    """The default constraint's checkers, built at start-up, and any other constraint's, built
    on first use and kept. Thread-safe (lru_cache; the checkers themselves are)."""

    def __init__(
        self,
        robot: RobotModel,
        default: RcmConstraint,
        checks: CheckSettings,
        obstacles: tuple[Obstacle, ...],
        execution_margin: float,
    ):
        self.robot, self.default, self.margin = robot, default, execution_margin
        self.patient = patient_body(obstacles) if checks.obstacles else None
        self.defaults = {
            mode: ValidityChecker(robot, default, replace(checks, needle=mode), obstacles)
            for mode in NEEDLE_MODES
        }
        self._resolved = lru_cache(maxsize=CACHE_SIZE)(self._resolve)
        self._derived = lru_cache(maxsize=CACHE_SIZE * len(NEEDLE_MODES))(self._derive)
        self._search = lru_cache(maxsize=CACHE_SIZE)(self._search_checker)
        self.default_search = self._search_checker(default)  # kept apart: clear() keeps it

    def resolve(self, constraint: RcmConstraint | None) -> RcmConstraint:
        """A request's constraint (None = the default), checked against the robot and the scene:
        on a patient body, a zero outward normal means the body's surface normal at the port (and
        a zero max_tilt then the default constraint's). Raises PlanError (INVALID_REQUEST)."""
        if constraint is None or constraint == self.default:
            return self.default
        return self._resolved(constraint)

    def checker(self, constraint: RcmConstraint | None, needle: str) -> ValidityChecker:
        """The checks of the scene for a resolved `constraint` (None = the default) with the
        needle in the given mode (checks.NEEDLE_MODES)."""
        if constraint is None or constraint == self.default:
            return self.defaults[needle]
        return self._derived(constraint, needle)

    def search(self, constraint: RcmConstraint) -> ValidityChecker:
        """The checker a search plans with: the tolerance less the execution margin (when the
        margin leaves some), so that execution has room before the controller's watchdog."""
        return self.default_search if constraint == self.default else self._search(constraint)

    def clear(self) -> None:
        """Forget every constraint but the default (what a planner that never met them costs)."""
        for cache in (self._resolved, self._derived, self._search):
            cache.cache_clear()

    def _resolve(self, constraint: RcmConstraint) -> RcmConstraint:
        if violation := port_in_base(self.robot, constraint.point):
            raise PlanError(ErrorCode.INVALID_REQUEST, violation)
        body = self.patient
        if body is not None and not constraint.has_orientation:
            constraint = replace(
                constraint,
                outward_normal=body.surface_normal(constraint.point),
                max_tilt=constraint.max_tilt or self.default.max_tilt,
            )
        try:  # its through-port checker checks the port against the body: made once, kept
            self.checker(constraint, "through_port")
        except ConstraintError as error:
            raise PlanError(ErrorCode.INVALID_REQUEST, str(error)) from error
        return constraint

    def _derive(self, constraint: RcmConstraint, needle: str) -> ValidityChecker:
        return self.defaults[needle].for_port(constraint)

    def _search_checker(self, constraint: RcmConstraint) -> ValidityChecker:
        checker, margin = self.checker(constraint, "through_port"), self.margin
        if margin <= 0.0 or margin >= constraint.tolerance:
            return checker
        return checker.narrowed(constraint.tolerance - margin)

"""The space the planners search, as OMPL splits it: the iiwa's joint box and, when projecting, the
RCM manifold inside it (Berenson's CBiRRT steps on it); every motion checked by the
ValidityChecker.
"""

from __future__ import annotations

import numpy as np

from .checks import ValidityChecker
from .projection import project_to_rcm
from .robot import RobotData


class ConstrainedSpace:
    """The joint box of the robot and, when `projection` is on, the RCM manifold inside it."""

    def __init__(self, checker: ValidityChecker, projection: bool):
        self.checker = checker
        self.robot = checker.robot
        self.projection = projection
        self.point = checker.constraint.point
        self._data = None
        # Projection is converged well below any tolerance, so that straight edges between
        # projected nodes stay within a small fraction of it.
        self.projection_tolerance = 1e-7

    @property
    def data(self) -> RobotData:
        """Scratch data of the Python path (not built when the kernel does the work)."""
        if self._data is None:
            self._data = RobotData(self.robot)
        return self._data

    def sample_uniform(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.robot.lower, self.robot.upper)

    def project(self, q: np.ndarray) -> np.ndarray | None:
        result = project_to_rcm(
            self.data, q, self.point, tolerance=self.projection_tolerance, max_iterations=12
        )
        return result.q if result.converged else None

    def steer(self, q_from: np.ndarray, q_to: np.ndarray, step: float) -> np.ndarray | None:
        """A step of at most `step` rad from q_from towards q_to, then onto the manifold if
        projecting."""
        delta = q_to - q_from
        distance = float(np.linalg.norm(delta))
        q = q_to.copy() if distance <= step else q_from + delta * (step / distance)
        return self.project(q) if self.projection else q

    def walk(self, q_from: np.ndarray, q_to: np.ndarray, step: float):
        """Yield configurations stepping from q_from towards q_to (projected when projecting), each
        joined to the previous one by a checked edge, until q_to is reached, progress stops, or a
        step or edge fails. The last yielded configuration is q_to itself when it arrives."""
        q, distance = q_from, float(np.linalg.norm(q_to - q_from))
        while distance > 1e-9:
            if distance <= step and self.checker.check_edge(q, q_to).ok:
                # The last step goes straight to q_to, also when q_to lies off the manifold (a raw
                # start or goal), where projected steps would never arrive.
                yield q_to.copy()
                return
            q_new = self.steer(q, q_to, step)
            if q_new is None:
                return
            new_distance = float(np.linalg.norm(q_to - q_new))
            if new_distance >= distance or not self.checker.check_edge(q, q_new).ok:
                return
            q, distance = q_new, new_distance
            yield q

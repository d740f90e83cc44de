"""Sampling-based planners over the iiwa's joint space under the RCM constraint.

Split as in OMPL: `ConstrainedSpace` (joint box, sampling, steering, optional projection onto the RCM
manifold), `ValidityChecker` (checks.py), `PlanningTask` (start, goal, limits) and the planners:

  rrt, rrt_star, informed_rrt_star   the seed report's algorithms and parameters, with the seed
                                     code's faults fixed (every new node and its whole edge checked,
                                     rewiring around the new node, goal leaf checked, every edge
                                     counted); rejecting by default, projecting on request
  rrt_connect                        bidirectional, extends by projected steps on the manifold
                                     (Berenson's CBiRRT)
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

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
        self.data = RobotData(self.robot)
        # Projection is converged well below any tolerance, so that straight edges between
        # projected nodes stay within a small fraction of it.
        self.projection_tolerance = 1e-7

    def sample_uniform(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.robot.lower, self.robot.upper)

    def project(self, q: np.ndarray) -> np.ndarray | None:
        result = project_to_rcm(self.data, q, self.point, tolerance=self.projection_tolerance,
                                max_iterations=12)
        return result.q if result.converged else None

    def steer(self, q_from: np.ndarray, q_to: np.ndarray, step: float) -> np.ndarray | None:
        """A step of at most `step` rad from q_from towards q_to, then onto the manifold if projecting."""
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


@dataclass(frozen=True)
class PlanningTask:
    start: np.ndarray
    goal: np.ndarray
    goal_tolerance: float = 0.005   # rad
    max_iterations: int = 300
    time_limit: float = 10.0        # s
    step_size: float = 0.0          # rad, 0 = planner default
    seed: int = 0                   # 0 = nondeterministic


@dataclass
class SearchResult:
    path: np.ndarray | None          # (n, 7) from start to the last configuration, or None
    iterations: int
    nodes: int
    best_distance: float             # rad, closest any tree node came to the goal (to the other tree)
    time_to_first_solution: float = math.nan
    stopped_by: str = ""             # "solved", "iterations" or "time_limit"

    @property
    def solved(self) -> bool:
        return self.path is not None


class Tree:
    """A search tree in joint space, stored in growing arrays for vectorised nearest-neighbour queries."""

    def __init__(self, root: np.ndarray, capacity: int = 1024):
        self.q = np.empty((capacity, root.size))
        self.parent = np.empty(capacity, dtype=np.int64)
        self.cost = np.empty(capacity)
        self.children: list[set[int]] = []
        self.size = 0
        self.add(root, -1, 0.0)

    def add(self, q: np.ndarray, parent: int, cost: float) -> int:
        if self.size == len(self.q):
            grow = len(self.q)
            self.q = np.vstack([self.q, np.empty_like(self.q[:grow])])
            self.parent = np.concatenate([self.parent, np.empty(grow, dtype=np.int64)])
            self.cost = np.concatenate([self.cost, np.empty(grow)])
        index = self.size
        self.q[index], self.parent[index], self.cost[index] = q, parent, cost
        self.children.append(set())
        if parent >= 0:
            self.children[parent].add(index)
        self.size += 1
        return index

    def distances(self, q: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self.q[:self.size] - q, axis=1)

    def nearest(self, q: np.ndarray) -> int:
        return int(np.argmin(self.distances(q)))

    def near(self, q: np.ndarray, radius: float) -> np.ndarray:
        return np.flatnonzero(self.distances(q) <= radius)

    def reparent(self, index: int, parent: int, cost: float) -> None:
        self.children[self.parent[index]].discard(index)
        self.parent[index] = parent
        self.children[parent].add(index)
        shift = cost - self.cost[index]
        stack = [index]
        while stack:   # the whole subtree's cost-to-come moves by the same amount
            node = stack.pop()
            self.cost[node] += shift
            stack.extend(self.children[node])

    def path_to(self, index: int) -> np.ndarray:
        indices = []
        while index >= 0:
            indices.append(index)
            index = int(self.parent[index])
        return self.q[indices[::-1]].copy()


class Planner:
    """Common loop bookkeeping: random generator, iteration and time limits."""
    name = ""
    default_step = 0.01

    def __init__(self, space: ConstrainedSpace, task: PlanningTask, settings: dict | None = None):
        self.space = space
        self.checker = space.checker
        self.task = task
        self.settings = dict(settings or {})
        self.rng = np.random.default_rng(task.seed if task.seed != 0 else None)
        self.step = task.step_size or float(self.settings.get("max_step", self.default_step))
        self._deadline = math.inf

    def solve(self) -> SearchResult:
        self._started = time.perf_counter()
        self._deadline = self._started + self.task.time_limit
        return self._solve()

    def _out_of_time(self) -> bool:
        return time.perf_counter() > self._deadline

    def _elapsed(self) -> float:
        return time.perf_counter() - self._started

    def _edge_ok(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        return self.checker.check_edge(q0, q1).ok

    def _solve(self) -> SearchResult:
        raise NotImplementedError


class SeedRRT(Planner):
    """The seed's RRT: goal-biased uniform samples, a fractional step capped at max_step, stop at the
    first node within goal_tolerance of the goal."""
    name = "rrt"

    def __init__(self, space, task, settings=None):
        super().__init__(space, task, settings)
        self.goal_bias = float(self.settings.get("goal_bias", 0.7))
        self.extend_fraction = float(self.settings.get("extend_fraction", 0.05))

    def _sample(self) -> np.ndarray:
        return self.task.goal.copy() if self.rng.random() < self.goal_bias else self.space.sample_uniform(self.rng)

    def _extend(self, tree: Tree, q_rand: np.ndarray) -> tuple[int, np.ndarray] | None:
        """Nearest node and the new configuration towards q_rand, its edge checked; None if invalid."""
        near = tree.nearest(q_rand)
        q_near = tree.q[near]
        distance = float(np.linalg.norm(q_rand - q_near))
        if distance == 0.0:
            return None
        q_new = self.space.steer(q_near, q_rand, min(self.extend_fraction * distance, self.step))
        if q_new is None or not self._edge_ok(q_near, q_new):
            return None
        return near, q_new

    def _solve(self) -> SearchResult:
        task = self.task
        tree = Tree(task.start)
        best = float(np.linalg.norm(task.start - task.goal))
        iteration = 0
        for iteration in range(1, task.max_iterations + 1):
            if self._out_of_time():
                return SearchResult(None, iteration - 1, tree.size, best, stopped_by="time_limit")
            extension = self._extend(tree, self._sample())
            if extension is None:
                continue
            near, q_new = extension
            index = tree.add(q_new, near, tree.cost[near] + float(np.linalg.norm(q_new - tree.q[near])))
            distance = float(np.linalg.norm(q_new - task.goal))
            best = min(best, distance)
            if distance <= task.goal_tolerance:
                return SearchResult(tree.path_to(index), iteration, tree.size, distance,
                                    self._elapsed(), "solved")
        return SearchResult(None, iteration, tree.size, best, stopped_by="iterations")


class SeedRRTStar(SeedRRT):
    """The seed's RRT*: runs every iteration; choose-parent and rewiring within the neighbourhood
    radius of the new node; returns the cheapest path into the goal region."""
    name = "rrt_star"

    def __init__(self, space, task, settings=None):
        super().__init__(space, task, settings)
        self.radius = float(self.settings.get("neighbourhood_radius", 0.03))

    def _goal_node(self, tree: Tree) -> int | None:
        distances = tree.distances(self.task.goal)
        inside = np.flatnonzero(distances <= self.task.goal_tolerance)
        if inside.size == 0:
            return None
        return int(inside[np.argmin(tree.cost[inside] + distances[inside])])

    def _informed_sample(self, tree: Tree, goal_node: int) -> np.ndarray:
        return self._sample()

    def _solve(self) -> SearchResult:
        task = self.task
        tree = Tree(task.start)
        best = float(np.linalg.norm(task.start - task.goal))
        first_solution, goal_node, iteration = math.nan, None, 0
        stopped_by = "iterations"
        for iteration in range(1, task.max_iterations + 1):
            if self._out_of_time():
                iteration -= 1
                stopped_by = "time_limit"
                break
            q_rand = self._sample() if goal_node is None else self._informed_sample(tree, goal_node)
            extension = self._extend(tree, q_rand)
            if extension is None:
                continue
            near, q_new = extension
            parent, cost = near, tree.cost[near] + float(np.linalg.norm(q_new - tree.q[near]))
            neighbours = tree.near(q_new, self.radius)
            for candidate in neighbours:
                if self._out_of_time():   # a dense neighbourhood costs many edge checks: keep the limit
                    break
                candidate_cost = tree.cost[candidate] + float(np.linalg.norm(q_new - tree.q[candidate]))
                if candidate_cost < cost and self._edge_ok(tree.q[candidate], q_new):
                    parent, cost = int(candidate), candidate_cost
            index = tree.add(q_new, parent, cost)
            for neighbour in neighbours:   # rewire around the new node
                if neighbour == parent:
                    continue
                if self._out_of_time():
                    break
                through_new = cost + float(np.linalg.norm(tree.q[neighbour] - q_new))
                if through_new < tree.cost[neighbour] and self._edge_ok(q_new, tree.q[neighbour]):
                    tree.reparent(int(neighbour), index, through_new)
            best = min(best, float(np.linalg.norm(q_new - task.goal)))
            if best <= task.goal_tolerance:
                goal_node = self._goal_node(tree)
                if math.isnan(first_solution):
                    first_solution = self._elapsed()
        goal_node = self._goal_node(tree)
        if goal_node is None:
            return SearchResult(None, iteration, tree.size, best, stopped_by=stopped_by)
        return SearchResult(tree.path_to(goal_node), iteration, tree.size,
                            float(np.linalg.norm(tree.q[goal_node] - task.goal)), first_solution, "solved")


class SeedInformedRRTStar(SeedRRTStar):
    """RRT* that, once a solution of cost c exists, samples the prolate hyperspheroid with foci at the
    start and the goal and transverse diameter c (Gammell et al.), where a shorter path must lie."""
    name = "informed_rrt_star"

    def __init__(self, space, task, settings=None):
        super().__init__(space, task, settings)
        start, goal = task.start, task.goal
        self._centre = (start + goal) / 2
        self._c_min = float(np.linalg.norm(goal - start))
        first_axis = (goal - start) / self._c_min if self._c_min > 0 else np.eye(start.size)[0]
        # Rotation taking the first coordinate axis onto start -> goal.
        u, _, vt = np.linalg.svd(np.outer(first_axis, np.eye(start.size)[0]))
        middle = np.ones(start.size)
        middle[-1] = np.linalg.det(u) * np.linalg.det(vt.T)
        self._rotation = u @ np.diag(middle) @ vt

    def _informed_sample(self, tree: Tree, goal_node: int) -> np.ndarray:
        if self.rng.random() < self.goal_bias:   # the goal bias stays on, as in the uniform phase
            return self.task.goal.copy()
        c_best = tree.cost[goal_node] + float(np.linalg.norm(tree.q[goal_node] - self.task.goal))
        if c_best <= self._c_min:
            return self.task.goal.copy()
        dims = self.task.start.size
        radii = np.full(dims, math.sqrt(c_best ** 2 - self._c_min ** 2) / 2)
        radii[0] = c_best / 2
        for _ in range(100):   # reject the rare samples outside the joint box
            ball = self.rng.normal(size=dims)
            ball *= self.rng.random() ** (1.0 / dims) / np.linalg.norm(ball)
            q = self._rotation @ (radii * ball) + self._centre
            if self.space.robot.within_limits(q):
                return q
        return self.space.sample_uniform(self.rng)


class RRTConnect(Planner):
    """Bidirectional RRT whose trees grow by projected steps on the RCM manifold (CBiRRT): every node
    lies on the manifold, every edge is checked densely."""
    name = "rrt_connect"
    default_step = 0.15

    def _connect(self, tree: Tree, target: np.ndarray) -> tuple[int, bool]:
        """Grow `tree` from its nearest node towards `target` by projected steps until it arrives,
        stops making progress, or an edge fails. Returns (last node, arrived)."""
        index = tree.nearest(target)
        for q_new in self.space.walk(tree.q[index], target, self.step):
            index = tree.add(q_new, index, tree.cost[index] + float(np.linalg.norm(q_new - tree.q[index])))
        return index, bool(np.linalg.norm(tree.q[index] - target) <= 1e-9)

    def _solve(self) -> SearchResult:
        task = self.task
        start_tree, goal_tree = Tree(task.start), Tree(task.goal)
        best = float(np.linalg.norm(task.start - task.goal))
        # Try the direct connection first: on a smooth manifold it often succeeds.
        index, arrived = self._connect(start_tree, task.goal)
        if arrived:
            return SearchResult(start_tree.path_to(index), 0, start_tree.size + goal_tree.size, 0.0,
                                self._elapsed(), "solved")
        trees = [start_tree, goal_tree]
        iteration = 0
        for iteration in range(1, task.max_iterations + 1):
            if self._out_of_time():
                return SearchResult(None, iteration - 1, start_tree.size + goal_tree.size, best,
                                    stopped_by="time_limit")
            grow, other = trees
            q_rand = self.space.sample_uniform(self.rng)
            if self.space.projection:
                q_rand = self.space.project(q_rand)
                if q_rand is None:
                    trees.reverse()
                    continue
            size_before = grow.size
            index, _ = self._connect(grow, q_rand)
            if grow.size > size_before:   # the tree grew: try to join the other tree to its new end
                other_index, arrived = self._connect(other, grow.q[index])
                best = min(best, float(np.linalg.norm(other.q[other_index] - grow.q[index])))
                if arrived:
                    start_index, goal_index = (index, other_index) if grow is start_tree else (other_index, index)
                    path = np.vstack([start_tree.path_to(start_index), goal_tree.path_to(goal_index)[::-1][1:]])
                    return SearchResult(path, iteration, start_tree.size + goal_tree.size, 0.0,
                                        self._elapsed(), "solved")
            trees.reverse()
        return SearchResult(None, iteration, start_tree.size + goal_tree.size, best, stopped_by="iterations")


PLANNERS = {cls.name: cls for cls in (SeedRRT, SeedRRTStar, SeedInformedRRTStar, RRTConnect)}

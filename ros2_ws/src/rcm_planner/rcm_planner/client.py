"""RcmPlannerClient: a Python API over /rcm_planner/plan and /rcm_planner/plan_insertion (in the
spirit of nav2_simple_commander).

    import rclpy
    from rcm_planner.client import RcmPlannerClient
    rclpy.init()
    client = RcmPlannerClient()
    client.wait_for_server()
    response = client.plan(goal=[0.768, 0.406, 0.262, -0.773, -0.644, 1.401, 0.0], planner="rrt_connect")
    print(response.success, response.message, response.metrics.planning_time)
    inserted = client.plan_insertion(goal_tip=[0.77, 0.52, 0.40], execute=True)   # from outside the body
    print(inserted.phase_names, inserted.phase_starts)
    client.plan_insertion(retract=True, execute=True)                              # and back out
    client.destroy()
"""
from __future__ import annotations

from typing import Sequence

import rclpy
from geometry_msgs.msg import Point
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rcm_msgs.srv import PlanInsertion, PlanPath

from .conversions import constraint_to_msg
from .core import RcmConstraint

SERVICE = "/rcm_planner/plan"
INSERTION_SERVICE = "/rcm_planner/plan_insertion"


def _with_targets(request, start, goal, goal_tip, constraint):
    """The fields PlanPath and PlanInsertion requests share; None leaves the node's default."""
    request.start = [float(v) for v in start] if start is not None else []
    request.goal = [float(v) for v in goal] if goal is not None else []
    if goal_tip is not None:
        request.goal_tip = Point(x=float(goal_tip[0]), y=float(goal_tip[1]), z=float(goal_tip[2]))
    if constraint is not None:
        request.rcm = constraint_to_msg(constraint)
    return request


class RcmPlannerClient:
    """Owns a small node; every call blocks until the planner answers or the timeout passes."""

    def __init__(self, node_name: str = "rcm_planner_client", node: Node | None = None):
        """Pass `node` to use your own (this client then spins it; do not spin it elsewhere)."""
        self._own_node = node is None
        self.node = node or rclpy.create_node(node_name)
        self._client = self.node.create_client(PlanPath, SERVICE)
        self._insertion_client = self.node.create_client(PlanInsertion, INSERTION_SERVICE)
        self._executor = SingleThreadedExecutor(context=self.node.context)
        self._executor.add_node(self.node)

    def wait_for_server(self, timeout: float = 10.0) -> bool:
        """Both services (one node serves them)."""
        return self._client.wait_for_service(timeout_sec=timeout) and \
            self._insertion_client.wait_for_service(timeout_sec=timeout)

    def plan(self, *, goal: Sequence[float] | None = None, goal_tip: Sequence[float] | None = None,
             start: Sequence[float] | None = None, planner: str = "", constraint: RcmConstraint | None = None,
             max_iterations: int = 0, step_size: float = 0.0, goal_tolerance: float = 0.0,
             time_limit: float = 0.0, seed: int = 0, execute: bool = False,
             timeout: float = 120.0) -> PlanPath.Response:
        """Joint angles in rad, positions in m. Raises TimeoutError when no answer comes in time."""
        request = PlanPath.Request(planner=planner, max_iterations=max_iterations, step_size=step_size,
                                   goal_tolerance=goal_tolerance, time_limit=time_limit, seed=seed,
                                   execute=execute)
        return self.call(_with_targets(request, start, goal, goal_tip, constraint), timeout)

    def plan_insertion(self, *, start: Sequence[float] | None = None, constraint: RcmConstraint | None = None,
                       approach_distance: float = 0.0, insertion_depth: float = 0.0,
                       goal: Sequence[float] | None = None, goal_tip: Sequence[float] | None = None,
                       planner: str = "", retract: bool = False, execute: bool = False, seed: int = 0,
                       time_limit: float = 0.0, timeout: float = 300.0) -> PlanInsertion.Response:
        """Insertion through the port from outside the body (retract=True: back out). Joint angles in
        rad, distances in m; with execute=True the call returns after the motion (slow: the insertion
        runs at the node's insertion_speed)."""
        request = PlanInsertion.Request(approach_distance=float(approach_distance),
                                        insertion_depth=float(insertion_depth), planner=planner,
                                        retract=retract, execute=execute, seed=seed, time_limit=float(time_limit))
        return self.call(_with_targets(request, start, goal, goal_tip, constraint), timeout)

    def call(self, request, timeout: float = 120.0):
        """Send a ready-made PlanPath or PlanInsertion request."""
        client, name = ((self._insertion_client, INSERTION_SERVICE) if isinstance(request, PlanInsertion.Request)
                        else (self._client, SERVICE))
        future = client.call_async(request)
        self._executor.spin_until_future_complete(future, timeout_sec=timeout)
        if not future.done():
            client.remove_pending_request(future)
            raise TimeoutError(f"{name} did not answer within {timeout:g} s")
        return future.result()

    def destroy(self) -> None:
        self._executor.shutdown()
        self.node.destroy_client(self._client)
        self.node.destroy_client(self._insertion_client)
        if self._own_node:
            self.node.destroy_node()

"""planner_node: the RCM plan service, a thin ROS 2 adapter around rcm_planner.core.RcmPlanner.

Service  /rcm_planner/plan           rcm_msgs/srv/PlanPath
         /rcm_planner/plan_insertion rcm_msgs/srv/PlanInsertion (approach, insertion through the port,
                                     RCM motion; or retraction)
Publishes /rcm_planner/trajectory    trajectory_msgs/JointTrajectory (reliable, transient local: the last plan)
          /rcm_planner/markers       visualization_msgs/MarkerArray (frame world, transient local)
          /rcm_planner/rcm_error     std_msgs/Float64 (m, live, from /joint_states)
          /iiwa/joint_trajectory     trajectory_msgs/JointTrajectory, when a request has execute: true
Subscribes /joint_states             sensor_msgs/JointState (start of requests with an empty start)
           /iiwa/trajectory_status   std_msgs/String (JSON from iiwa_sim: waits for the execution result)

Parameters mirror config/planner_node.yaml (problem, default_planner, checks.*, planners.<name>.*, ...).
Requests are served concurrently (reentrant callback group, multi-threaded executor).
"""
from __future__ import annotations

import json
import sys
import threading
import time

import numpy as np
import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rcm_msgs.srv import PlanInsertion, PlanPath
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from .conversions import constraint_from_msg, metrics_to_msg, trajectory_to_msg
from .core import ConstraintError, ErrorCode, PlannerSettings, PlanRequest, RcmPlanner, tool_geometry
from .core.insertion import InsertionPlanner, InsertionRequest
from .markers import plan_markers

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
JOINT_STATE_MAX_AGE = 1.0     # s: an older joint state is not a current start
JOINT_STATE_WAIT = 5.0        # s to wait for one when a request needs it (just after bring-up, discovery can take seconds)
EXECUTION_MARGIN = 10.0       # s beyond the trajectory's duration to wait for the simulator's result
SIMULATOR_SILENCE = 1.5       # s without /joint_states during an execution: the simulator stopped
EXECUTION_POLL = 0.1          # s between checks for the simulator while waiting for its result
SUBSCRIBER_WAIT = 3.0         # s for the simulator's /iiwa/joint_trajectory subscription to be discovered
TERMINAL_STATES = {"succeeded", "rejected", "preempted"}


def _flatten(prefix: str, values: dict) -> dict:
    flat = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(_flatten(f"{name}.", value))
        else:
            flat[name] = value
    return flat


def _nest(flat: dict) -> dict:
    nested: dict = {}
    for name, value in flat.items():
        *parents, leaf = name.split(".")
        level = nested
        for parent in parents:
            level = level.setdefault(parent, {})
        level[leaf] = value
    return nested


class PlannerNode(Node):
    def __init__(self):
        super().__init__("planner_node")
        defaults = PlannerSettings.load().__dict__
        for name, value in _flatten("", defaults).items():
            self.declare_parameter(name, value)
        values = {name: self.get_parameter(name).value for name in _flatten("", defaults)}
        self.planner = RcmPlanner(PlannerSettings.from_dict(_nest(values)))
        self.insertion = InsertionPlanner(self.planner)
        self.robot = self.planner.robot
        self._robot_data = self.robot.create_data()
        self._active_constraint = self.planner.default_constraint

        self._state_lock = threading.Condition()
        self._joint_state: tuple[float, np.ndarray] | None = None   # (receive time, positions)
        self._status = threading.Condition()
        self._statuses: list[tuple[int, dict]] = []   # (sequence number, status), the last few
        self._status_count = 0

        requests = ReentrantCallbackGroup()
        self._trajectory_pub = self.create_publisher(JointTrajectory, "/rcm_planner/trajectory", LATCHED)
        self._markers_pub = self.create_publisher(MarkerArray, "/rcm_planner/markers", LATCHED)
        self._command_pub = self.create_publisher(JointTrajectory, "/iiwa/joint_trajectory", 10)
        # The 100 Hz joint states live on a companion node spun by a single-threaded executor: rclpy's
        # multi-threaded executor costs about a whole core at that message rate (measured), the
        # single-threaded one a few percent. Requests stay concurrent on the multi-threaded one.
        self.state_listener = rclpy.create_node("planner_node_state_listener", context=self.context)
        self._rcm_error_pub = self.state_listener.create_publisher(Float64, "/rcm_planner/rcm_error", 10)
        self.state_listener.create_subscription(JointState, "/joint_states", self._on_joint_state, 10)
        self.create_subscription(String, "/iiwa/trajectory_status", self._on_status, LATCHED,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.create_service(PlanPath, "/rcm_planner/plan", self._on_plan, callback_group=requests)
        self.create_service(PlanInsertion, "/rcm_planner/plan_insertion", self._on_plan_insertion,
                            callback_group=requests)
        self._markers_pub.publish(plan_markers(self._active_constraint, self.get_clock().now().to_msg(),
                                               scene=self.planner.problem.obstacles))
        self.get_logger().info(
            f"ready: problem {self.planner.settings.problem}, default planner "
            f"{self.planner.settings.default_planner}, services /rcm_planner/plan, /rcm_planner/plan_insertion")

    # -- inputs ---------------------------------------------------------------------------------
    def _on_joint_state(self, msg: JointState) -> None:
        index = {name: i for i, name in enumerate(msg.name)}
        if any(name not in index for name in self.robot.joint_names) or len(msg.position) != len(msg.name):
            return
        q = np.array([msg.position[index[name]] for name in self.robot.joint_names])
        if not np.all(np.isfinite(q)):
            return
        with self._state_lock:
            self._joint_state = (time.monotonic(), q)
            constraint = self._active_constraint
            self._state_lock.notify_all()
        base, tip = self._robot_data.tool(q)
        self._rcm_error_pub.publish(Float64(data=tool_geometry(base, tip, constraint.point).rcm_distance))

    def _on_status(self, msg: String) -> None:
        try:
            status = json.loads(msg.data)
        except json.JSONDecodeError:
            self.get_logger().warning(f"ignoring malformed /iiwa/trajectory_status: {msg.data!r}")
            return
        with self._status:
            self._status_count += 1
            self._statuses = self._statuses[-19:] + [(self._status_count, status)]
            self._status.notify_all()

    def _current_start(self) -> tuple[np.ndarray | None, str]:
        with self._state_lock:
            self._state_lock.wait_for(lambda: self._joint_state is not None and
                                      time.monotonic() - self._joint_state[0] <= JOINT_STATE_MAX_AGE,
                                      timeout=JOINT_STATE_WAIT)
            state = self._joint_state
        if state is None:
            return None, f"no /joint_states received within {JOINT_STATE_WAIT:g} s (is the simulator running?)"
        age = time.monotonic() - state[0]
        if age > JOINT_STATE_MAX_AGE:
            return None, f"the last /joint_states is {age:.1f} s old (is the simulator running?)"
        return state[1], ""

    # -- the service ----------------------------------------------------------------------------
    def _on_plan(self, request: PlanPath.Request, response: PlanPath.Response) -> PlanPath.Response:
        return self._answer(f"plan {request.planner or self.planner.settings.default_planner}", self._serve,
                            request, response)

    def _on_plan_insertion(self, request: PlanInsertion.Request,
                           response: PlanInsertion.Response) -> PlanInsertion.Response:
        return self._answer("retraction" if request.retract else "insertion", self._serve_insertion,
                            request, response)

    def _answer(self, what: str, serve, request, response):
        try:
            serve(request, response)
        except Exception as error:   # a bug must not take the service down: report it
            self.get_logger().error(f"{what} request failed unexpectedly: {error!r}")
            response.success, response.error_code = False, int(ErrorCode.INVALID_REQUEST)
            response.message = f"internal error: {error!r}"
        summary = f"{what}: {response.message}"
        # rclpy ties a severity to each logging call site: one call per severity.
        if response.success:
            self.get_logger().info(summary)
        else:
            self.get_logger().warning(summary)
        return response

    def _fail(self, response, code: ErrorCode, message: str) -> None:
        response.success, response.error_code, response.message = False, int(code), message

    def _inputs(self, request, response):
        """The request's constraint, start and goal tip, or None after filling in the failure."""
        try:
            constraint = constraint_from_msg(request.rcm)
        except ConstraintError as error:
            return self._fail(response, ErrorCode.INVALID_REQUEST, str(error))
        start = np.array(request.start) if len(request.start) else None
        if start is None:
            start, why = self._current_start()
            if start is None:
                return self._fail(response, ErrorCode.NO_JOINT_STATE, f"start is empty and {why}")
        tip = request.goal_tip
        goal_tip = None if len(request.goal) or (tip.x, tip.y, tip.z) == (0.0, 0.0, 0.0) else [tip.x, tip.y, tip.z]
        return constraint, start, goal_tip

    def _serve(self, request: PlanPath.Request, response: PlanPath.Response) -> None:
        if (inputs := self._inputs(request, response)) is None:
            return
        constraint, start, goal_tip = inputs
        result = self.planner.plan(PlanRequest(
            planner=request.planner, start=start, goal=np.array(request.goal) if len(request.goal) else None,
            goal_tip=goal_tip, constraint=constraint, max_iterations=request.max_iterations,
            step_size=request.step_size, goal_tolerance=request.goal_tolerance, time_limit=request.time_limit,
            seed=request.seed))
        self._respond(request, response, result, constraint)

    def _serve_insertion(self, request: PlanInsertion.Request, response: PlanInsertion.Response) -> None:
        response.port_crossing_time = -1.0   # until a plan says otherwise
        if (inputs := self._inputs(request, response)) is None:
            return
        constraint, start, goal_tip = inputs
        result = self.insertion.plan(InsertionRequest(
            start=start, constraint=constraint, approach_distance=request.approach_distance,
            insertion_depth=request.insertion_depth, goal=np.array(request.goal) if len(request.goal) else None,
            goal_tip=goal_tip, planner=request.planner, retract=request.retract, seed=request.seed,
            time_limit=request.time_limit))
        if result.success:
            response.phase_names, response.phase_starts = list(result.phase_names), list(result.phase_starts)
            response.port_crossing_time = result.port_crossing_time
        self._respond(request, response, result, constraint)

    def _respond(self, request, response, result, constraint) -> None:
        """Fill the response of a plan or insertion result; publish and execute a successful plan."""
        response.metrics = metrics_to_msg(result.metrics)
        if not result.success:
            return self._fail(response, result.code, result.message)
        trajectory = trajectory_to_msg(result.trajectory, self.robot.joint_names)
        trajectory.header.stamp = self.get_clock().now().to_msg()
        response.trajectory = trajectory
        response.success, response.error_code, response.message = True, int(ErrorCode.SUCCESS), result.message
        self._publish_plan(result.trajectory, trajectory, self.planner.request_constraint(constraint))
        if request.execute:
            executed, message = self._execute(trajectory, result.trajectory.duration)
            response.message += f"; {message}"
            if not executed:
                response.success, response.error_code = False, int(ErrorCode.EXECUTION_FAILED)

    def _publish_plan(self, timed, trajectory: JointTrajectory, constraint) -> None:
        with self._state_lock:
            self._active_constraint = constraint
        data = self.robot.create_data()
        tips = np.array([data.tool(q)[1] for q in timed.positions])
        self._trajectory_pub.publish(trajectory)
        self._markers_pub.publish(plan_markers(constraint, trajectory.header.stamp, start_tip=tips[0],
                                               goal_tip=tips[-1], tip_path=tips,
                                               scene=self.planner.problem.obstacles))

    def _execute(self, trajectory: JointTrajectory, duration: float) -> tuple[bool, str]:
        """Send to the controller and, when it reports status, wait for the outcome."""
        # Right after bring-up, discovery may not have matched the simulator's subscription yet.
        waited_until = time.monotonic() + SUBSCRIBER_WAIT
        while self._command_pub.get_subscription_count() == 0:
            if time.monotonic() > waited_until:
                return False, (f"execution failed: nothing subscribes to /iiwa/joint_trajectory within "
                               f"{SUBSCRIBER_WAIT:g} s (is the simulator running?)")
            time.sleep(EXECUTION_POLL)
        command = JointTrajectory(joint_names=trajectory.joint_names, points=trajectory.points)
        # header.stamp zero: start on receipt, as joint_trajectory_controller does.
        with self._status:
            sent_after = self._status_count
        self._command_pub.publish(command)
        if self.count_publishers("/iiwa/trajectory_status") == 0:
            return True, "sent to /iiwa/joint_trajectory (no status topic to confirm execution)"
        timeout = duration + EXECUTION_MARGIN
        deadline = time.monotonic() + timeout
        # A killed simulator sends no final status (and DDS may take many seconds to notice that its
        # publisher is gone): when its /joint_states stop, fail now instead of at the deadline.
        watch_states = self._joint_state_age() <= JOINT_STATE_MAX_AGE
        with self._status:
            while True:
                outcome = self._execution_outcome(sent_after)
                if outcome is not None:
                    return outcome
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False, f"execution failed: no result from the simulator within {timeout:.0f} s"
                if watch_states and (silence := self._joint_state_age()) > SIMULATOR_SILENCE:
                    return False, (f"execution failed: simulator stopped during execution (no /joint_states "
                                   f"for {silence:.1f} s)")
                self._status.wait(min(remaining, EXECUTION_POLL))

    def _joint_state_age(self) -> float:
        with self._state_lock:
            state = self._joint_state
        return float("inf") if state is None else time.monotonic() - state[0]

    def _execution_outcome(self, sent_after: int) -> tuple[bool, str] | None:
        """From the statuses received since sending (iiwa_sim numbers goals): ours is the first goal
        id that appears; it ends with its own final state, or when a later goal appears."""
        ours = None
        for number, status in self._statuses:
            # "idle" (id 0) is a simulator starting up, never the outcome of our goal.
            if number <= sent_after or "id" not in status or status.get("state") == "idle":
                continue
            if ours is None:
                ours = status["id"]
            if status["id"] != ours:
                return False, "execution preempted by a newer trajectory"
            if status.get("state") == "succeeded":
                return True, "executed"
            if status.get("state") in TERMINAL_STATES:
                return False, f"execution {status['state']}: {status.get('reason', '')}".rstrip(": ")
        return None


def _spin(executor) -> None:
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    try:
        node = PlannerNode()
        states = SingleThreadedExecutor()
        states.add_node(node.state_listener)
        threading.Thread(target=_spin, args=(states,), name="joint_states", daemon=True).start()
        executor = MultiThreadedExecutor(num_threads=6)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as error:   # bad parameters or problem file: one clear line, no traceback
        rclpy.logging.get_logger("planner_node").fatal(f"cannot start: {error}")
        return 1
    finally:
        if node is not None:
            node.state_listener.destroy_node()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

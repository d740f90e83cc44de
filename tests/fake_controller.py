"""A controller that accepts every /iiwa/execute_trajectory goal and never ends it (no result, no
feedback): what a hung controller looks like to the planner. It reports a cancel request and ends
the goal then.

    python fake_controller.py [ACCEPT_AFTER]   # s before it accepts a goal (default 0)
"""

import signal
import sys
import threading
import time

import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from rcm_msgs.action import ExecuteTrajectory

GOAL_SERVICE = "/iiwa/execute_trajectory/_action/send_goal"


def _sees_a_goal_client(node) -> bool:
    for name, namespace in node.get_node_names_and_namespaces():
        clients = node.get_client_names_and_types_by_node(name, namespace)
        if any(service == GOAL_SERVICE for service, _ in clients):
            return True
    return False


def main() -> None:
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("hung_controller")

    accept_after = float(sys.argv[1]) if len(sys.argv) > 1 else 0.0

    def accept(_) -> GoalResponse:
        stop.wait(accept_after)
        return GoalResponse.ACCEPT

    def hang(goal_handle):
        print(
            f"accepted a goal of {len(goal_handle.request.trajectory.points)} points", flush=True
        )
        while not stop.wait(0.05):
            if goal_handle.is_cancel_requested:
                print("cancel requested", flush=True)
                goal_handle.canceled()
                return ExecuteTrajectory.Result()
        goal_handle.abort()
        return ExecuteTrajectory.Result()

    ActionServer(
        node,
        ExecuteTrajectory,
        "/iiwa/execute_trajectory",
        execute_callback=hang,
        goal_callback=accept,
        cancel_callback=lambda _: CancelResponse.ACCEPT,
        callback_group=ReentrantCallbackGroup(),
    )
    executor = MultiThreadedExecutor(num_threads=2)
    executor.add_node(node)
    # Serving once it has discovered the planner's goal client: a goal sent before that could
    # have its answer dropped by the middleware (the server not yet matched with the client's
    # reader), and the planner would report an unanswered goal, not a hung one.
    deadline = time.monotonic() + 10.0
    while not _sees_a_goal_client(node) and time.monotonic() < deadline and not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
    print("serving /iiwa/execute_trajectory", flush=True)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.1)
    executor.shutdown()
    rclpy.shutdown()


if __name__ == "__main__":
    main()

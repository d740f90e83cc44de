"""RecordingActionClient keeps every answer when a multi-threaded executor spins it: the goal
response, the cancel response and the result, even when each answer arrives before rclpy has
recorded its request (forced here: a pause after each request is sent, the window of
ros2/rclpy#1123 in which rclpy's own ActionClient drops the answer)."""

import threading
import time

import pytest
from action_msgs.msg import GoalStatus
from conftest import own_ros_node
from rclpy.action import ActionServer, CancelResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from trajectory_msgs.msg import JointTrajectoryPoint

from rcm_msgs.action import ExecuteTrajectory
from rcm_node_tools.action_client import RecordingActionClient

PAUSE = 0.3  # s after sending a request: a local answer comes within milliseconds


class PausedAfterSending:
    """An action client handle whose send_* calls pause after sending, before they return."""

    def __init__(self, handle):
        self._handle = handle

    def __getattr__(self, name):
        attribute = getattr(self._handle, name)
        if not name.startswith("send_"):
            return attribute

        def send(*args):
            sequence_number = attribute(*args)
            time.sleep(PAUSE)
            return sequence_number

        return send

    def __enter__(self):
        return self._handle.__enter__()

    def __exit__(self, *exception):
        return self._handle.__exit__(*exception)


def _run(goal_handle):
    """Ends a goal when it is canceled, at once otherwise (a goal of no points)."""
    while goal_handle.request.trajectory.points and not goal_handle.is_cancel_requested:
        time.sleep(0.01)
    if goal_handle.is_cancel_requested:
        goal_handle.canceled()
    else:
        goal_handle.succeed()
    return ExecuteTrajectory.Result(error_code=ExecuteTrajectory.Result.SUCCESSFUL)


@pytest.fixture
def paused_client():
    """A RecordingActionClient of an in-process server, pausing after each request, and the
    executor threads that spin both."""
    with own_ros_node("action_client") as node:
        group = ReentrantCallbackGroup()
        server = ActionServer(
            node,
            ExecuteTrajectory,
            "/test/execute",
            _run,
            callback_group=group,
            cancel_callback=lambda _: CancelResponse.ACCEPT,
        )
        client = RecordingActionClient(
            node, ExecuteTrajectory, "/test/execute", callback_group=group
        )
        executor = MultiThreadedExecutor(num_threads=3, context=node.context)
        executor.add_node(node)
        spinning = threading.Thread(target=executor.spin, daemon=True)
        spinning.start()
        try:
            assert client.wait_for_server(timeout_sec=10), "no action server"
            client._client_handle = PausedAfterSending(client._client_handle)
            yield client
        finally:
            client._client_handle = client._client_handle._handle
            executor.shutdown()
            spinning.join(5)
            client.destroy()
            server.destroy()


def _done(future, what: str, timeout: float = 5.0):
    deadline = time.monotonic() + timeout
    while not future.done():
        assert time.monotonic() < deadline, f"{what} never came (the answer was dropped)"
        time.sleep(0.01)
    return future.result()


def test_goal_response_and_result_arriving_before_their_requests_are_recorded_are_kept(
    paused_client,
):
    handle = _done(paused_client.send_goal_async(ExecuteTrajectory.Goal()), "the goal response")
    assert handle.accepted
    result = _done(handle.get_result_async(), "the result")
    assert result.result.error_code == ExecuteTrajectory.Result.SUCCESSFUL


def test_cancel_response_arriving_before_its_request_is_recorded_is_kept(paused_client):
    running = ExecuteTrajectory.Goal()
    running.trajectory.points = [JointTrajectoryPoint(positions=[0.0] * 7)]  # runs until canceled
    handle = _done(paused_client.send_goal_async(running), "the goal response")
    answer = _done(handle.cancel_goal_async(), "the cancel response")
    assert [bytes(g.goal_id.uuid) for g in answer.goals_canceling] == [bytes(handle.goal_id.uuid)]
    result = _done(handle.get_result_async(), "the result")
    assert result.status == GoalStatus.STATUS_CANCELED

"""An rclpy action client that keeps every answer when a multi-threaded executor spins it.

rclpy's ActionClient (the Jazzy wheels on PyPI) sends a goal, cancel or result request first and
records its sequence number after: an executor thread that takes the answer in between finds no
record and drops it ("Ignoring unexpected goal response. There may be more than one action
server"), and the request's future never completes (ros2/rclpy#1123). A planner_node whose
execution lost its goal response this way waited out ANSWER_WAIT and reported a failure while the
simulator ran the goal. Here a request is sent and recorded under one lock, and an answer is
looked up only once no request is between the two.
"""

import threading

from rclpy.action import ActionClient


class RecordingActionClient(ActionClient):
    """ActionClient whose requests are recorded before their answers can be looked up."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._sending = threading.Lock()

    def send_goal_async(self, *args, **kwargs):
        with self._sending:
            return super().send_goal_async(*args, **kwargs)

    def _cancel_goal_async(self, goal_handle):
        with self._sending:
            return super()._cancel_goal_async(goal_handle)

    def _get_result_async(self, goal_handle):
        with self._sending:
            return super()._get_result_async(goal_handle)

    async def execute(self, taken_data):
        # An answer in taken_data belongs to a request sent before it was taken: if that request
        # is not recorded yet, its sender holds the lock until it is.
        with self._sending:
            pass
        await super().execute(taken_data)

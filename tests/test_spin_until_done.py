"""rcm_node_tools.spin_until_done, which RcmPlannerClient waits with: a long-lived client's waits
leave nothing behind in its executor, where rclpy's spin_until_future_complete leaves a task per
spin (ros2/rclpy#1702: each later request got slower). A real service over DDS in this process."""

import threading

import pytest
import rclpy
import rclpy.task
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from std_srvs.srv import Trigger

from rcm_node_tools import spin_until_done

REQUESTS = 40


@pytest.fixture
def service_and_client():
    context = rclpy.Context()
    rclpy.init(context=context)
    server = rclpy.create_node("spin_probe_server", context=context)
    server.create_service(Trigger, "spin_probe", lambda _, response: response)
    serving = MultiThreadedExecutor(context=context)
    serving.add_node(server)
    node = rclpy.create_node("spin_probe_client", context=context)
    client = node.create_client(Trigger, "spin_probe")
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=serving.spin, daemon=True)
    spinner.start()
    assert client.wait_for_service(timeout_sec=10.0)
    yield client, executor
    serving.shutdown()
    executor.shutdown()
    rclpy.try_shutdown(context=context)
    spinner.join(5.0)


def test_waits_leave_no_tasks_behind(service_and_client):
    client, executor = service_and_client
    for _ in range(REQUESTS):
        assert spin_until_done(executor, client.call_async(Trigger.Request()), 10.0)
    assert len(executor._tasks) <= 2  # rclpy's wait leaves one or more per request


def test_rclpy_wait_would_leave_tasks_behind(service_and_client):
    """The reason for spin_until_done: if rclpy fixes this, the helper can go."""
    client, executor = service_and_client
    for _ in range(REQUESTS):
        future = client.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=10.0)
        assert future.done()
    assert len(executor._tasks) >= REQUESTS


def test_a_timeout_returns_not_done(service_and_client):
    _, executor = service_and_client
    assert not spin_until_done(executor, rclpy.task.Future(), 0.2)

"""Test set-up: DDS isolated to this machine and this run; every started process is cleaned up."""

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

# Before anything imports rclpy: a domain of our own, discovery on localhost only, so parallel runs
# and other ROS users on the network never see our nodes.
os.environ["ROS_DOMAIN_ID"] = os.environ.get("RCM_TEST_DOMAIN_ID", str(100 + os.getpid() % 100))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")

# The tests' helper modules assert too: their failures explained like the tests' own.
pytest.register_assert_rewrite("bag_helpers", "sim_helpers")


class Processes:
    """Processes started by one test, each in its own process group; all stopped at teardown
    (SIGINT, then SIGTERM, then SIGKILL), also when the test fails."""

    def __init__(self, log_dir: Path):
        self.log_dir = log_dir
        self.running: list[tuple[subprocess.Popen, Path]] = []

    def start(self, name: str, command: list[str], **kwargs) -> subprocess.Popen:
        log = self.log_dir / f"{name}.log"
        with log.open("w") as output:  # the child keeps its own copy of the descriptor
            process = subprocess.Popen(
                command,
                stdout=output,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                start_new_session=True,
                **kwargs,
            )
        self.running.append((process, log))
        return process

    def wait_for_plan_service(self, client, timeout: float = 60.0) -> None:
        """Until `client` (an RcmPlannerClient) sees /rcm_planner/plan; fails with the logs of any
        process that died meanwhile."""
        deadline = time.monotonic() + timeout
        while not client.wait_for_server(timeout=0.5):
            for process, _ in self.running:
                assert process.poll() is None, self.log(process)
            assert time.monotonic() < deadline, "plan service did not appear:\n" + "\n".join(
                self.log(process) for process, _ in self.running
            )

    def log(self, process: subprocess.Popen) -> str:
        return next(log for p, log in self.running if p is process).read_text()

    def stop_all(self) -> None:
        for process, _ in self.running:
            for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
                if process.poll() is not None:
                    break
                try:
                    os.killpg(process.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    process.wait(wait)
                except subprocess.TimeoutExpired:
                    continue


@pytest.fixture
def processes(tmp_path):
    started = Processes(tmp_path)
    yield started
    started.stop_all()


@pytest.fixture
def ros_node():
    """An rclpy context and node for the test process itself, shut down afterwards."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f"test_{os.getpid()}_{time.monotonic_ns()}", context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)

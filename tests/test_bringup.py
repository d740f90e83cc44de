"""`rcm bringup`: starts the nodes with prefixed logs, stops all on SIGINT or when one dies."""

import os
import queue
import signal
import subprocess
import threading
import time

import pytest

from rcm_planner.bringup import executable


class Output:
    """The bring-up's output lines, read in a thread so that waiting never blocks."""

    def __init__(self, process):
        self.lines: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(
            target=lambda: [self.lines.put(line) for line in process.stdout], daemon=True
        ).start()

    def wait_for(self, text, timeout):
        """The first line, seen before or arriving within `timeout` s, that contains `text`."""
        earlier = next((line for line in self.seen if text in line), None)
        if earlier is not None:
            return earlier
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            self.seen.append(line)
            if text in line:
                return line
        pytest.fail(f"no {text!r} within {timeout} s:\n" + "".join(self.seen))


@pytest.fixture
def bringup():
    process = subprocess.Popen(
        [str(executable("rcm_planner", "rcm")), "bringup", "--no-recorder"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )
    yield process, Output(process)
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def test_sigint_stops_every_node(bringup):
    process, output = bringup
    assert output.wait_for("ready", 30).startswith("[planner] ")
    output.wait_for("simulating", 30)
    assert any(line.startswith("[sim") for line in output.seen)
    os.kill(process.pid, signal.SIGINT)
    assert process.wait(20) == 0
    output.wait_for("[bringup] stopping", 5)


def test_a_dying_node_stops_the_others_and_is_named(bringup):
    process, output = bringup
    output.wait_for("simulating", 30)
    children = subprocess.run(
        ["pgrep", "-P", str(process.pid), "-f", "sim_node"], capture_output=True, text=True
    ).stdout.split()
    assert len(children) == 1, f"expected one sim_node child of the bring-up, found {children}"
    os.kill(int(children[0]), signal.SIGKILL)
    assert process.wait(30) == 1
    output.wait_for("sim killed by SIGKILL; stopping the others", 5)

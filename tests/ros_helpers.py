"""Waiting in the tests' own ROS node: spinning until a condition holds, and reading a process's
output lines without blocking, and a DDS domain with nothing in it."""

import os
import queue
import threading
import time

import pytest


def empty_domain() -> int:
    """A domain no test starts a node in: the test domains are 100-163 (conftest), or the one
    RCM_TEST_DOMAIN_ID gives."""
    domain = int(os.environ["ROS_DOMAIN_ID"])
    return domain % 100 if domain >= 100 else (domain + 50) % 100


def spin_until(executor, condition, timeout: float, what: str, alive=None) -> None:
    """Spin `executor` until `condition()` holds; fail after `timeout` s naming `what`. `alive`,
    when given, is called on every turn and fails the wait at once when a process has died."""
    deadline = time.monotonic() + timeout
    while not condition():
        if alive is not None:
            alive()
        assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
        executor.spin_once(timeout_sec=0.05)


class Output:
    """The bring-up's output lines, read in a thread so that waiting never blocks."""

    def __init__(self, process):
        self.lines: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        self._reader = threading.Thread(
            target=lambda: [self.lines.put(line) for line in process.stdout], daemon=True
        )
        self._reader.start()

    def everything(self, timeout: float = 10) -> list[str]:
        """Every line, once the output has ended (the process and its children are gone)."""
        self._reader.join(timeout)
        assert not self._reader.is_alive(), "the output did not end"
        while not self.lines.empty():
            self.seen.append(self.lines.get())
        return self.seen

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

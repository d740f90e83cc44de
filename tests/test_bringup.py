"""`rcm bringup`: starts the nodes with prefixed logs, stops all on SIGINT or when one dies."""

import os
import signal
import subprocess
import time

import pytest
from ros_helpers import Output

from rcm_planner.bringup import executable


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


def children_of(pid: int) -> list[int]:
    found = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(child) for child in found.split()]


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM])
def test_one_signal_stops_every_node_without_escalation(bringup, stop_signal):
    """Every node ends on the signal the bring-up passes on: none needs SIGTERM or SIGKILL."""
    process, output = bringup
    assert output.wait_for("ready", 30).startswith("[planner] ")
    output.wait_for("simulating", 30)
    assert any(line.startswith("[sim") for line in output.seen)
    children = children_of(process.pid)
    assert len(children) == 2, f"expected planner and simulator, found {children}"
    os.kill(process.pid, stop_signal)
    assert process.wait(20) == 0
    output.wait_for("[bringup] stopping", 5)
    assert not [pid for pid in children if alive(pid)], "nodes outlived the bring-up"
    escalated = [line for line in output.everything() if "did not stop" in line]
    assert not escalated, escalated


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


def test_a_second_bringup_in_the_domain_is_refused_and_starts_nothing(bringup, tmp_path):
    process, output = bringup
    output.wait_for("ready", 30)
    # rcm demo starts a bring-up of its own: refused the same way, before it writes anything.
    for command, option in (("bringup", "--bag-dir"), ("demo", "--out")):
        written = tmp_path / f"second_{command}"
        second = subprocess.run(
            [str(executable("rcm_planner", "rcm")), command, option, str(written)],
            capture_output=True,
            text=True,
            stdin=subprocess.DEVNULL,
            timeout=60,
        )
        assert second.returncode == 1, second.stdout + second.stderr
        domain = os.environ["ROS_DOMAIN_ID"]
        assert (
            f"rcm {command}: error: another planner is running in ROS_DOMAIN_ID {domain}: "
            "process" in second.stderr
        ), second.stderr
        assert "planner_node" in second.stderr
        assert "ROS_DOMAIN_ID=" in second.stderr.split("own, e.g.")[1]
        assert "Traceback" not in second.stdout + second.stderr and not second.stdout
        assert not written.exists()
    assert process.poll() is None  # the first one runs on


@pytest.mark.parametrize(
    "package, node, what",
    [("iiwa_sim", "sim_node", "simulator"), ("rcm_planner", "planner_node", "planner")],
)
def test_a_second_node_in_the_domain_refuses_to_start(bringup, package, node, what):
    process, output = bringup
    output.wait_for("ready", 30)
    output.wait_for("simulating", 30)
    second = subprocess.run(
        [str(executable(package, node))],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=60,
    )
    assert second.returncode == 1, second.stdout + second.stderr
    assert (
        f"cannot start: another {what} is running in ROS_DOMAIN_ID"
        in second.stdout + second.stderr
    )
    assert process.poll() is None


def test_bad_arguments_are_refused_before_anything_starts(tmp_path):
    bag = tmp_path / "bag"
    run = subprocess.run(
        [
            str(executable("rcm_planner", "rcm")),
            "bringup",
            "--real-time-factor",
            "-1",
            "--bag-dir",
            str(bag),
        ],
        capture_output=True,
        text=True,
        stdin=subprocess.DEVNULL,
        timeout=60,
    )
    assert run.returncode == 2 and "--real-time-factor: must be >= 0" in run.stderr
    assert "Traceback" not in run.stderr and not run.stdout and not bag.exists()


@pytest.mark.parametrize("moment", [0.2, 1.0, 2.5])
@pytest.mark.parametrize(
    "package, node",
    [("iiwa_sim", "sim_node"), ("rcm_planner", "planner_node"), ("rcm_planner", "recorder_node")],
)
def test_a_node_stopped_while_it_starts_exits_cleanly(tmp_path, package, node, moment):
    """What a bring-up does to the others when one node fails at start: SIGINT at any moment of
    their start-up (here `moment` s in: importing, loading models, joining the graph) ends them
    with exit 0, no traceback, and no empty bag left behind."""
    process = subprocess.Popen(
        [str(executable(package, node))],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        stdin=subprocess.DEVNULL,
        cwd=tmp_path,
        start_new_session=True,
    )
    time.sleep(moment)  # not a synchronisation: any moment must do
    process.send_signal(signal.SIGINT)
    output = process.communicate(timeout=20)[0]
    assert process.returncode == 0, output
    assert "Traceback" not in output and "terminate called" not in output, output
    bags = tmp_path / "out" / "bags"
    assert not bags.exists() or not any(bags.iterdir()), list(bags.iterdir())

"""Every node of the project stops cleanly on one or two SIGINTs (Ctrl-C in a terminal reaches the
whole process group, and `ros2 launch` sends one more) and on SIGTERM; node names stay unique when
a launch file renames the node (`-r __node:=...`, which applies to every node of the process)."""

import os
import signal
import time

import pytest

from rcm_planner.bringup import executable

NODES = {
    "sim_node": ("iiwa_sim", "sim_node", "simulating"),
    "planner_node": ("rcm_planner", "planner_node", "ready"),
    "recorder_node": ("rcm_planner", "recorder_node", "recording to"),
}
SIGNALS = {
    "SIGINT": (signal.SIGINT,),
    "two SIGINTs": (signal.SIGINT, signal.SIGINT),
    "SIGTERM": (signal.SIGTERM,),
}


def wait_for_line(processes, process, text: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while text not in processes.log(process):
        assert process.poll() is None, processes.log(process)
        assert time.monotonic() < deadline, f"no {text!r}:\n{processes.log(process)}"
        time.sleep(0.05)


@pytest.mark.parametrize("signals", list(SIGNALS), ids=list(SIGNALS))
@pytest.mark.parametrize("name", list(NODES))
def test_a_node_stops_cleanly_on_signals(processes, tmp_path, name, signals):
    package, program, ready = NODES[name]
    arguments = (
        ["--ros-args", "-p", f"output_dir:={tmp_path / 'bag'}"] if name == "recorder_node" else []
    )
    process = processes.start(name, [str(executable(package, program)), *arguments], cwd=tmp_path)
    wait_for_line(processes, process, ready)
    time.sleep(0.3)  # into its steady state: spinning, publishing
    for sig in SIGNALS[signals]:
        os.killpg(process.pid, sig)
        time.sleep(0.02)  # the second one arrives during the shutdown
    code = process.wait(15)
    log = processes.log(process)
    assert code == 0, log
    assert (
        "Traceback" not in log and "KeyboardInterrupt" not in log and "terminate called" not in log
    ), log


def test_renamed_planner_node_keeps_a_unique_name_for_each_node(processes, ros_node):
    """`ros2 launch` passes name= as `-r __node:=NAME`: the planner's joint-state companion must
    not take the same name (rclpy: "Publisher already registered for node name"), nor the helper
    that asks a planner left on the graph whether it is alive (a SIGKILLed one stays there)."""
    killed = processes.start("killed", [str(executable("rcm_planner", "planner_node"))])
    wait_for_line(processes, killed, "ready")
    os.killpg(killed.pid, signal.SIGKILL)
    killed.wait(5)
    process = processes.start(
        "planner",
        [
            str(executable("rcm_planner", "planner_node")),
            "--ros-args",
            "-r",
            "__node:=rcm_planner_main",
        ],
    )
    wait_for_line(processes, process, "ready")
    deadline = time.monotonic() + 20
    while True:
        names = [name for name, _ in ros_node.get_node_names_and_namespaces()]
        if {"rcm_planner_main", "rcm_planner_main_joint_states"} <= set(
            names
        ) or time.monotonic() > deadline:
            break
        time.sleep(0.1)
    ours = [name for name in names if name.startswith("rcm_planner_main")]
    assert sorted(ours) == ["rcm_planner_main", "rcm_planner_main_joint_states"], names
    assert "already registered" not in processes.log(process)

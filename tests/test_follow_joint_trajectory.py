"""The code paths of a full ROS 2 install, with the stand-in control_msgs and tf2_msgs
(tests/standin_interfaces), end to end over DDS:

- planner_node executing through control_msgs/action/FollowJointTrajectory with the names of
  lbr_fri_ros2_stack (joints lbr_A1..lbr_A7, /lbr/joint_states,
  /lbr/joint_trajectory_controller/follow_joint_trajectory), on the simulator standing in for the
  LBR's joint_trajectory_controller; a supervisor's stop comes back PATH_TOLERANCE_VIOLATED;
- the simulator's live /tf and the recorder recording it as it is."""

import os
import shutil
import signal
import subprocess
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import Processes, own_ros_node
from ros_helpers import spin_until
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from rcm_planner.bringup import executable
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import load_problem
from rcm_planner.core.frames import PORT_FRAME
from rcm_planner.core.settings import config_dir

PATIENT = load_problem("seed_patient")
LBR = {
    "joint_names": [f"lbr_A{i}" for i in range(1, 8)],
    "joint_states_topic": "/lbr/joint_states",
}
ACTION = "/lbr/joint_trajectory_controller/follow_joint_trajectory"


@pytest.fixture(scope="module")
def lbr(tmp_path_factory, standin_env):
    processes = Processes(tmp_path_factory.mktemp("lbr"))
    processes.start_node(
        "sim",
        "iiwa_sim",
        "sim_node",
        env=standin_env,
        problem="seed_patient",
        follow_joint_trajectory_action=ACTION,
        **LBR,
    )
    profile = config_dir() / "lbr_fri_ros2_stack.yaml"  # the README's set-up for the LBR
    planner = [str(executable("rcm_planner", "planner_node")), "--ros-args"]
    processes.start("planner", [*planner, "--params-file", str(profile)], env=standin_env)
    with own_ros_node("lbr") as node:
        client = RcmPlannerClient(node=node)
        states: list[JointState] = []
        node.create_subscription(JointState, LBR["joint_states_topic"], states.append, 100)
        processes.wait_for_plan_service(client, timeout=60)
        yield SimpleNamespace(processes=processes, client=client, states=states)
        client.destroy()
    processes.stop_all()


def settle(lbr, states: int = 150) -> JointState:
    """The latest joint state, after `states` more: more than the subscription's queue of 100
    that filled while nobody spun (1.5 s)."""
    wanted = len(lbr.states) + states
    spin_until(lbr.client._executor, lambda: len(lbr.states) >= wanted, 10, "joint states")
    return lbr.states[-1]


def test_the_planner_executes_through_follow_joint_trajectory_with_the_lbr_names(lbr):
    response = lbr.client.plan(goal=PATIENT.goal, planner="rrt_connect", seed=1, execute=True)
    assert response.success, response.message
    assert response.message.endswith("; executed")
    assert list(response.trajectory.joint_names) == LBR["joint_names"]
    state = settle(lbr)
    assert list(state.name) == LBR["joint_names"]
    last = np.array(response.trajectory.points[-1].positions)
    assert np.abs(np.array(state.position) - last).max() < 0.01
    log = lbr.processes.log(next(p for p, _ in lbr.processes.running))
    assert f"actions: /iiwa/execute_trajectory, {ACTION}" in log


def test_rcm_plan_executes_through_the_planners_controller(lbr, standin_env):
    """The CLI executes itself (Ctrl-C cancels and waits): through the controller the planner's
    parameters name, its start checked against the joint states they name."""
    goal = [f"{q:.6f}" for q in PATIENT.start]
    run = subprocess.run(
        [shutil.which("rcm"), "plan", "--goal", *goal, "--execute"],
        env=standin_env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"executing through {ACTION}" in run.stderr
    assert "; executed" in run.stdout and "(100%)" in run.stderr
    state = settle(lbr)
    assert np.abs(np.array(state.position) - PATIENT.start).max() < 0.01


def test_a_supervisors_stop_comes_back_path_tolerance_violated(lbr):
    def stop_soon():
        subprocess.run([shutil.which("rcm"), "stop"], capture_output=True, timeout=60)

    timer = threading.Timer(4.0, stop_soon)  # the retraction lasts half a minute
    timer.start()
    try:
        response = lbr.client.plan_insertion(retract=True, goal=PATIENT.home, execute=True)
    finally:
        timer.join()
    assert not response.success and response.error_code == response.EXECUTION_FAILED
    assert f"{ACTION}: PATH_TOLERANCE_VIOLATED (-4)" in response.message, response.message
    assert "stopped on request" in response.message, response.message


def test_the_simulators_live_tf_is_recorded_as_it_is(lbr, tmp_path, standin_env):
    bag = tmp_path / "bag"
    recorder = lbr.processes.start_node(
        "recorder",
        "rcm_planner",
        "recorder_node",
        env=standin_env,
        output_dir=str(bag),
        topics=[LBR["joint_states_topic"], "/tf", "/tf_static"],
    )
    deadline = time.monotonic() + 30
    while "recording /tf_static" not in lbr.processes.log(recorder):
        assert time.monotonic() < deadline, lbr.processes.log(recorder)
        time.sleep(0.1)
    time.sleep(3.0)  # three seconds of the simulator's transforms
    os.killpg(recorder.pid, signal.SIGINT)
    assert recorder.wait(20) == 0, lbr.processes.log(recorder)
    with AnyReader([bag]) as reader:
        by_topic = {c.topic: c for c in reader.connections}
        assert by_topic["/tf"].msgtype == "tf2_msgs/msg/TFMessage"
        messages = {
            topic: [
                reader.deserialize(raw, c.msgtype)
                for c, _, raw in reader.messages(connections=[by_topic[topic]])
            ]
            for topic in ("/tf", "/tf_static", LBR["joint_states_topic"])
        }
    moving, static = messages["/tf"], messages["/tf_static"]
    assert len(moving) > 50  # of about 300 (a loaded machine drops some)
    # The simulator's fixed frames and the planner's port frame, both live broadcasters.
    fixed = {t.child_frame_id for m in static for t in m.transforms}
    assert {"iiwa_link_0", PORT_FRAME} <= fixed, fixed
    assert {"iiwa_link_1", "iiwa_link_7"} <= {
        t.child_frame_id for m in moving for t in m.transforms
    }
    # Published with each joint state, at its stamp: the recorded transforms are the live ones.
    states = messages[LBR["joint_states_topic"]]
    stamps = {(m.header.stamp.sec, m.header.stamp.nanosec) for m in states}
    tf_stamps = {
        (t.header.stamp.sec, t.header.stamp.nanosec) for m in moving for t in m.transforms
    }
    assert tf_stamps <= stamps

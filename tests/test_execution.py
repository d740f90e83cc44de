"""Planner + simulator over DDS: a planned seed motion executed in MuJoCo keeps the RCM."""

import time

import numpy as np
import pytest
from ros_helpers import spin_until
from sensor_msgs.msg import JointState

from rcm_msgs.srv import PlanPath
from rcm_planner.bringup import executable
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import JOINT_NAMES, RobotModel, load_problem, tool_geometry


@pytest.fixture
def system(processes, ros_node):
    sim = processes.start("sim", [str(executable("iiwa_sim", "sim_node"))])
    planner = processes.start("planner", [str(executable("rcm_planner", "planner_node"))])
    client = RcmPlannerClient(node=ros_node)
    processes.wait_for_plan_service(client, timeout=30)
    states = []
    ros_node.create_subscription(JointState, "/joint_states", states.append, 100)
    spin_until(client._executor, lambda: states, 20, "/joint_states from the simulator")
    yield client, states
    for process in (sim, planner):
        assert process.poll() is None, processes.log(process)


def positions(states):
    return np.array([[s.position[list(s.name).index(n)] for n in JOINT_NAMES] for s in states])


def test_executed_seed_motion_keeps_the_rcm(system):
    client, states = system
    strict = load_problem("seed_strict")
    # There and back. The seed's rejecting planners are left to the demo (fixed start, so a fixed
    # plan): their paths run up to the tolerance, and the servo's tracking error comes on top.
    for goal in (strict.goal, strict.start):
        before = len(states)
        # Start empty: from the simulator's measured joint state, as a user's ros2 service call
        # does.
        response = client.plan(goal=goal, planner="rrt_connect", seed=2, execute=True, timeout=60)
        assert response.success and response.error_code == PlanPath.Response.SUCCESS, (
            response.message
        )
        assert response.message.endswith("executed"), response.message
        settle = time.monotonic() + 0.3  # the joint states that follow the end of the motion
        spin_until(
            client._executor, lambda settle=settle: time.monotonic() > settle, 5, "settling"
        )
        measured = positions(states[before:])
        assert len(measured) > 50
        data = RobotModel().create_data()
        executed = max(
            tool_geometry(*data.tool(q), strict.constraint.point).rcm_distance for q in measured
        )
        assert executed <= strict.constraint.tolerance, (
            f"executed RCM error {executed * 1e3:.3f} mm"
        )
        final = np.array(response.trajectory.points[-1].positions)
        assert np.abs(measured[-1] - final).max() < 5e-4, np.abs(measured[-1] - final).max()
        assert executed < 1e-3  # projected plan: the executed error is the servo's tracking only


def test_the_running_simulators_tool_matches_pinocchio(system):
    """The live RCM error the running simulator computes from MuJoCo's tool sites, for a port
    placed 2-3 cm off the motion (so every millimetre of a tool-frame mismatch shows), equals
    Pinocchio's from the measured positions in the same feedback message."""
    client, _ = system
    strict = load_problem("seed_strict")
    planned = client.plan(goal=strict.goal, planner="rrt_connect", seed=4)
    assert planned.success, planned.message
    port = strict.constraint.point + np.array([0.02, -0.01, 0.015])
    assert client.execute(planned.trajectory, rcm_point=port, wait=False) is None
    feedback = {}
    deadline = time.monotonic() + 60
    while not feedback or feedback[max(feedback)].progress < 0.9:
        assert time.monotonic() < deadline, "no feedback near the trajectory's end within 60 s"
        latest = client.execution_feedback()
        if latest is not None:
            feedback[latest.time_from_start] = latest
        time.sleep(0.01)
    assert client.execution_result().succeeded
    assert len(feedback) >= 8, f"{len(feedback)} feedback messages"
    data = RobotModel().create_data()
    for message in feedback.values():
        pinocchio = tool_geometry(*data.tool(np.array(message.positions)), port).rcm_distance
        assert pinocchio > 5e-3
        assert abs(message.rcm_error - pinocchio) < 1e-6, (message.rcm_error, pinocchio)

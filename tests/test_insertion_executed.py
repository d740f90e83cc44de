"""Insertion and retraction over DDS (/rcm_planner/plan_insertion), executed in the simulator:
every measured joint state enters the body only through the port, and the latched markers show the
scene (the patient and the table)."""

import time

import numpy as np
import pytest
from insertion_helpers import BODY, PLANNER, PORT, PROBLEM, assert_only_through_the_port
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from rcm_msgs.srv import PlanInsertion
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import tool_geometry

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def spin_for(executor, seconds):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def test_executed_insertion_and_retraction_enter_the_body_only_through_the_port(
    processes, ros_node
):
    sim, planner, client, states = start_sim_at_home_and_planner(processes, ros_node)
    assert_executed_insertion_enters_only_through_the_port(client, states)
    assert_executed_retraction_leaves_through_the_port(client, states)
    assert_markers_show_the_patient_and_the_table(client, ros_node)
    assert "scene: table, torso" in processes.log(sim)
    for process in (sim, planner):
        assert process.poll() is None, processes.log(process)


def start_sim_at_home_and_planner(processes, ros_node):
    """The simulator (the arm at home, the default scene) and planner_node, a client of the planner
    and the joint states as they come, once the first has come."""
    sim, planner = processes.start_sim_at_home_and_planner(PROBLEM)
    client = RcmPlannerClient(node=ros_node)
    processes.wait_for_plan_service(client, timeout=60)
    states = []
    ros_node.create_subscription(JointState, "/joint_states", states.append, 100)
    deadline = time.monotonic() + 20
    while not states:
        assert time.monotonic() < deadline, "no /joint_states"
        client._executor.spin_once(timeout_sec=0.05)
    return sim, planner, client, states


def measured(states, since):
    names = list(PLANNER.robot.joint_names)
    return np.array([[s.position[list(s.name).index(n)] for n in names] for s in states[since:]])


def assert_executed_insertion_enters_only_through_the_port(client, states):
    before = len(states)
    response = client.plan_insertion(
        approach_distance=0.02, insertion_depth=0.05, seed=3, execute=True
    )
    assert response.success and response.error_code == PlanInsertion.Response.SUCCESS, (
        response.message
    )
    assert (
        list(response.phase_names) == ["approach", "insertion"] and len(response.phase_starts) == 2
    )
    assert response.message.endswith("executed"), response.message
    assert (
        0.0 < response.port_crossing_time < response.trajectory.points[-1].time_from_start.sec + 1
    )
    spin_for(client._executor, 0.3)
    inserting = measured(states, before)
    assert len(inserting) > 100
    assert_only_through_the_port(inserting, "executed insertion")
    data = PLANNER.robot.create_data()
    tools = [data.tool(q) for q in inserting]
    inside = [
        tool_geometry(base, tip, PORT.point).rcm_distance
        for base, tip in tools
        if BODY.depth_value(tip) < 1.0
    ]
    assert inside and max(inside) <= PORT.tolerance, max(inside)
    assert BODY.depth_value(data.tool(inserting[-1])[1]) < 1.0  # ends with the tip in the body


def assert_executed_retraction_leaves_through_the_port(client, states):
    before = len(states)
    response = client.plan_insertion(retract=True, approach_distance=0.02, seed=3, execute=True)
    assert response.success, response.message
    assert list(response.phase_names) == ["retraction"]
    spin_for(client._executor, 0.3)
    retracting = measured(states, before)
    assert_only_through_the_port(retracting, "executed retraction")
    out = PLANNER.robot.create_data().tool(retracting[-1])[1]
    assert BODY.depth_value(out) > 1.0 and np.linalg.norm(out - PORT.point) == pytest.approx(
        0.02, abs=2e-3
    )


def assert_markers_show_the_patient_and_the_table(client, ros_node):
    """The patient and the table are in the (latched) markers, as the simulator's scene shows
    them."""
    markers = []
    ros_node.create_subscription(MarkerArray, "/rcm_planner/markers", markers.append, LATCHED)
    deadline = time.monotonic() + 10
    while not markers:
        assert time.monotonic() < deadline, "no /rcm_planner/markers"
        client._executor.spin_once(timeout_sec=0.05)
    scene = {m.text: m for m in markers[-1].markers if m.ns == "rcm_planner_scene"}
    assert set(scene) == {"table", "torso"}
    torso = scene["torso"]
    assert torso.type == Marker.SPHERE and torso.scale.z == pytest.approx(2 * BODY.shape.radii[2])
    assert [torso.pose.position.x, torso.pose.position.y, torso.pose.position.z] == pytest.approx(
        BODY.shape.center.tolist()
    )

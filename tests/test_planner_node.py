"""planner_node in a subprocess, called over DDS with RcmPlannerClient."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_helpers import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import Marker, MarkerArray

from rcm_msgs.srv import PlanPath
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import JOINT_NAMES, RobotModel, load_problem

ROOT = Path(__file__).resolve().parents[1]
PLANNER_NODE = ROOT / "ros2_ws/install/rcm_planner/lib/rcm_planner/planner_node"
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
SHORT_YAML = "{planner: rrt_connect, goal: [0.768, 0.406, 0.262, -0.773, -0.644, 1.401, 0.0]}"


def request_from_yaml(text: str) -> PlanPath.Request:
    """What `ros2 service call /rcm_planner/plan rcm_msgs/srv/PlanPath "<yaml>"` sends: the given
    fields set, every other field left at its default."""
    request = PlanPath.Request()
    for key, value in yaml.safe_load(text).items():
        setattr(request, key, value)
    return request


@pytest.fixture
def planner(processes, ros_node):
    process = processes.start("planner_node", [str(PLANNER_NODE)])
    client = RcmPlannerClient(node=ros_node)
    processes.wait_for_plan_service(client, timeout=30)
    yield process, client
    assert process.poll() is None, "planner_node died:\n" + processes.log(process)


def test_plan_over_dds_with_joint_states_as_start(planner, ros_node, processes):
    process, client = planner
    strict = load_problem("seed_strict")
    executor = client._executor  # the client spins the test's node

    # The start comes from /joint_states, as it would from the simulator.
    states = ros_node.create_publisher(JointState, "/joint_states", 10)
    errors = []
    ros_node.create_subscription(
        Float64, "/rcm_planner/rcm_error", lambda m: errors.append(m.data), 10
    )
    joint_state = JointState(name=list(JOINT_NAMES), position=strict.start.tolist())
    ros_node.create_timer(0.02, lambda: states.publish(joint_state))
    spin_until(executor, lambda: errors, 20, "/rcm_planner/rcm_error", processes.assert_alive)
    assert errors[-1] < 1e-9  # the start is on the RCM

    response = client.call(request_from_yaml(SHORT_YAML), timeout=60)
    assert response.success and response.error_code == PlanPath.Response.SUCCESS, response.message
    trajectory = response.trajectory
    assert list(trajectory.joint_names) == list(JOINT_NAMES)
    points = trajectory.points
    np.testing.assert_allclose(points[0].positions, strict.start, atol=1e-9)
    np.testing.assert_allclose(points[-1].positions, yaml.safe_load(SHORT_YAML)["goal"], atol=1e-9)
    times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in points]
    assert np.all(np.diff(times) > 0)
    assert all(len(p.positions) == 7 and len(p.velocities) == 7 for p in points)
    metrics = response.metrics
    assert metrics.waypoints == len(points) and metrics.max_rcm_error < strict.constraint.tolerance
    positions = np.array([p.positions for p in points])
    assert metrics.path_length == pytest.approx(
        np.sum(np.linalg.norm(np.diff(positions, axis=0), axis=1))
    )

    # A late subscriber still gets the last plan and the markers (transient local).
    latched, markers = [], []
    ros_node.create_subscription(
        JointTrajectory, "/rcm_planner/trajectory", latched.append, LATCHED
    )
    ros_node.create_subscription(MarkerArray, "/rcm_planner/markers", markers.append, LATCHED)
    spin_until(executor, lambda: latched and markers, 20, "latched trajectory and markers")
    assert len(latched[-1].points) == len(points)
    by_id = {m.id: m for m in markers[-1].markers}
    assert all(m.header.frame_id == "world" for m in by_id.values())
    assert by_id[0].type == Marker.SPHERE and by_id[0].scale.x == pytest.approx(
        2 * strict.constraint.tolerance
    )
    assert by_id[1].scale.x == pytest.approx(2 * strict.constraint.safety_radius)
    assert by_id[2].type == Marker.ARROW
    tips = np.array([[p.x, p.y, p.z] for p in by_id[5].points])
    assert by_id[5].type == Marker.LINE_STRIP and len(tips) == len(points)
    data = RobotModel().create_data()
    np.testing.assert_allclose(tips[-1], data.tool(positions[-1])[1], atol=1e-9)
    np.testing.assert_allclose(
        [by_id[3].pose.position.x, by_id[3].pose.position.y, by_id[3].pose.position.z],
        tips[0],
        atol=1e-9,
    )


def test_bad_requests_get_codes_and_the_node_keeps_serving(planner):
    _, client = planner
    strict = load_problem("seed_strict")
    no_state = client.plan(goal=strict.goal, timeout=10)
    assert (
        no_state.error_code == PlanPath.Response.NO_JOINT_STATE
        and "joint_states" in no_state.message
    )
    unknown = client.plan(start=strict.start, goal=strict.goal, planner="prm")
    assert unknown.error_code == PlanPath.Response.UNKNOWN_PLANNER
    bad_start = client.plan(start=strict.start_raw, goal=strict.goal)
    assert bad_start.error_code == PlanPath.Response.INVALID_START and "rcm" in bad_start.message
    request = PlanPath.Request(start=strict.start.tolist(), goal=strict.goal.tolist())
    request.rcm.tolerance = 0.01
    request.rcm.outward_normal.z = 2.0
    bad_normal = client.call(request, timeout=30)
    assert bad_normal.error_code == PlanPath.Response.INVALID_REQUEST
    assert "rcm.outward_normal" in bad_normal.message
    no_sim = client.plan(start=strict.start, goal=strict.goal, execute=True, seed=1)
    assert no_sim.error_code == PlanPath.Response.NO_JOINT_STATE, no_sim.message
    assert "execute: true checks the start" in no_sim.message and "simulator" in no_sim.message
    good = client.plan(start=strict.start, goal=strict.goal, planner="rrt", seed=2)
    assert good.success, good.message


@pytest.mark.parametrize(
    "parameter, words",
    [
        ("problem:=no_such_problem", ["problem 'no_such_problem' not found", "seed_patient"]),
        ("checks.orientation:=false", ["checks.orientation must be on", "torso"]),
        ("planners.rrt.goal_bais:=0.5", ["unknown parameters ['planners.rrt.goal_bais']"]),
        (
            "planners.rrt_star.neighbourhood_radius:=-1.0",
            ["planners.rrt_star.neighbourhood_radius must be a positive"],
        ),
        ("default_planner:=prm", ["default_planner 'prm' is not one of"]),
    ],
)
def test_bad_parameters_stop_the_node_with_one_clear_line(parameter, words):
    import subprocess

    from rcm_planner.bringup import executable

    run = subprocess.run(
        [str(executable("rcm_planner", "planner_node")), "--ros-args", "-p", parameter],
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
    )
    output = run.stdout + run.stderr
    assert run.returncode == 1, output
    assert "Traceback" not in output and "cannot start" in output, output
    for word in words:
        assert word in output, output

"""Bad input over DDS: one planner_node (and one sim_node) per module, many malformed requests
each.

Every bad request gets its specific error code and a message naming the field; no request crashes a
node, and afterwards a valid request still succeeds. The planner runs with no simulator in its DDS
domain (so "no /joint_states" and "execute while the simulator is down" are real); the simulator
for malformed trajectories runs in a second DDS domain of its own.

Unwritable bag paths are covered over DDS by tests/test_recorder.py
(test_bad_path_and_full_disk_give_clear_errors_and_the_node_serves_on) and offline by
tests/test_bag_writer.py (test_writer_refuses_existing_unwritable_and_bad_settings).
"""

import math
import os
import time
from types import SimpleNamespace

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Duration
from conftest import Processes
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from sim_helpers import status_dict
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from rcm_msgs.msg import TrajectoryStatus
from rcm_msgs.srv import PlanInsertion, PlanPath
from rcm_planner.bringup import executable
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import JOINT_NAMES, load_problem

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
R = PlanPath.Response
STRICT = load_problem("seed_strict")
C = STRICT.constraint
NAN, INF = math.nan, math.inf
INWARD = -C.outward_normal


def _replace(values, index, value):
    values = list(map(float, values))
    values[index] = value
    return values


def _shifted_goal():
    goal = STRICT.goal.copy()
    goal[0] += 0.05  # 40 mm off the RCM
    return goal.tolist()


def _rcm(**fields):
    """The default constraint's fields with some replaced (tolerance != 0: the request's own)."""
    values = {
        "point": C.point.tolist(),
        "outward_normal": C.outward_normal.tolist(),
        "tolerance": C.tolerance,
        "safety_radius": C.safety_radius,
        "max_tilt": C.max_tilt,
    }
    values.update(fields)
    return values


# id: (request fields, expected error code, substrings the message must contain)
CASES = {
    # start / goal shape and values
    "start_6_joints": (
        {"start": STRICT.start[:6].tolist()},
        R.INVALID_START,
        ["start", "7 joint angles", "got 6"],
    ),
    "start_8_joints": (
        {"start": STRICT.start.tolist() + [0.0]},
        R.INVALID_START,
        ["start", "got 8"],
    ),
    "goal_6_joints": ({"goal": STRICT.goal[:6].tolist()}, R.INVALID_GOAL, ["goal", "got 6"]),
    "goal_8_joints": ({"goal": STRICT.goal.tolist() + [0.0]}, R.INVALID_GOAL, ["goal", "got 8"]),
    "start_nan": ({"start": _replace(STRICT.start, 2, NAN)}, R.INVALID_START, ["start", "finite"]),
    "start_inf": ({"start": _replace(STRICT.start, 0, INF)}, R.INVALID_START, ["start", "finite"]),
    "goal_nan": ({"goal": _replace(STRICT.goal, 6, NAN)}, R.INVALID_GOAL, ["goal", "finite"]),
    "goal_minus_inf": (
        {"goal": _replace(STRICT.goal, 3, -INF)},
        R.INVALID_GOAL,
        ["goal", "finite"],
    ),
    "start_beyond_limit": (
        {"start": _replace(STRICT.start, 0, 3.0)},
        R.INVALID_START,
        ["start", "iiwa_joint_1", "outside"],
    ),
    "goal_beyond_limit": (
        {"goal": _replace(STRICT.goal, 6, -3.1)},
        R.INVALID_GOAL,
        ["goal", "iiwa_joint_7", "outside"],
    ),
    # RCM violations: which check, and by how much
    "start_off_rcm": (
        {"start": STRICT.start_raw.tolist()},
        R.INVALID_START,
        ["start violates", "rcm: 0.0108", "must be <= 0.01 m"],
    ),
    "goal_off_rcm": (
        {"goal": _shifted_goal()},
        R.INVALID_GOAL,
        ["goal violates", "rcm: 0.040", "must be <= 0.01 m"],
    ),
    # goal_tip
    "goal_tip_unreachable": (
        {"goal": [], "goal_tip": (C.point + 1.0 * INWARD).tolist()},
        R.INVALID_GOAL,
        ["goal_tip", "from the port", "needle is only"],
    ),
    "goal_tip_outside_safety_sphere": (
        {"goal": [], "goal_tip": (C.point + 0.3 * INWARD).tolist()},
        R.INVALID_GOAL,
        ["goal_tip", "outside the safety sphere", "rcm.safety_radius 0.25"],
    ),
    "goal_tip_nan": (
        {"goal": [], "goal_tip": [NAN, 0.1, 0.2]},
        R.INVALID_GOAL,
        ["goal_tip", "finite"],
    ),
    "no_goal_no_goal_tip": ({"goal": []}, R.INVALID_GOAL, ["goal", "goal_tip"]),
    # RCM constraint fields (tolerance 0 = the node's default by design: negative / NaN / absurd
    # instead)
    "tolerance_negative": (
        {"rcm": _rcm(tolerance=-0.01)},
        R.INVALID_REQUEST,
        ["rcm.tolerance", "-0.01"],
    ),
    "tolerance_nan": ({"rcm": _rcm(tolerance=NAN)}, R.INVALID_REQUEST, ["rcm.tolerance", "nan"]),
    "tolerance_5m": ({"rcm": _rcm(tolerance=5.0)}, R.INVALID_REQUEST, ["rcm.tolerance", "5.0"]),
    "point_nan": (
        {"rcm": _rcm(point=[0.6, NAN, 0.4])},
        R.INVALID_REQUEST,
        ["rcm.point", "finite"],
    ),
    "normal_inf": (
        {"rcm": _rcm(outward_normal=[0.0, INF, 0.0])},
        R.INVALID_REQUEST,
        ["rcm.outward_normal", "finite"],
    ),
    "normal_not_unit": (
        {"rcm": _rcm(outward_normal=[0.0, 0.0, 2.0])},
        R.INVALID_REQUEST,
        ["rcm.outward_normal", "unit", "norm is 2"],
    ),
    "normal_almost_unit": (
        {"rcm": _rcm(outward_normal=[0.0, 0.6, 0.7])},
        R.INVALID_REQUEST,
        ["rcm.outward_normal", "unit"],
    ),
    "normal_zero_with_max_tilt": (
        {"rcm": _rcm(outward_normal=[0.0, 0.0, 0.0])},
        R.INVALID_REQUEST,
        ["rcm.max_tilt", "rcm.outward_normal", "zero"],
    ),
    "safety_radius_negative": (
        {"rcm": _rcm(safety_radius=-0.1)},
        R.INVALID_REQUEST,
        ["rcm.safety_radius"],
    ),
    "safety_radius_nan": (
        {"rcm": _rcm(safety_radius=NAN)},
        R.INVALID_REQUEST,
        ["rcm.safety_radius"],
    ),
    "max_tilt_beyond_90deg": (
        {"rcm": _rcm(max_tilt=2.0)},
        R.INVALID_REQUEST,
        ["rcm.max_tilt", "2.0"],
    ),
    "point_in_base_capsule": (
        {"rcm": _rcm(point=[0.02, -0.03, 0.05])},
        R.INVALID_REQUEST,
        ["rcm.point", "inside the robot base", "iiwa_link_0"],
    ),
    "point_near_base_axis_below_shoulder": (
        {"rcm": _rcm(point=[0.1, 0.05, 0.3])},
        R.INVALID_REQUEST,
        ["rcm.point", "inside the robot base", "base axis", "shoulder"],
    ),
    # search parameters
    "step_size_negative": ({"step_size": -0.1}, R.INVALID_REQUEST, ["step_size", "-0.1"]),
    "step_size_nan": ({"step_size": NAN}, R.INVALID_REQUEST, ["step_size", "nan"]),
    "step_size_absurd": ({"step_size": 50.0}, R.INVALID_REQUEST, ["step_size", "50.0"]),
    "goal_tolerance_negative": ({"goal_tolerance": -1e-3}, R.INVALID_REQUEST, ["goal_tolerance"]),
    "goal_tolerance_absurd": (
        {"goal_tolerance": 10.0},
        R.INVALID_REQUEST,
        ["goal_tolerance", "10.0"],
    ),
    "time_limit_negative": ({"time_limit": -1.0}, R.INVALID_REQUEST, ["time_limit", "-1.0"]),
    "time_limit_inf": ({"time_limit": INF}, R.INVALID_REQUEST, ["time_limit", "inf"]),
    "time_limit_absurd": ({"time_limit": 1e6}, R.INVALID_REQUEST, ["time_limit", "1000000.0"]),
    "max_iterations_absurd": (
        {"max_iterations": 2_000_000_000},
        R.INVALID_REQUEST,
        ["max_iterations", "2000000000"],
    ),
    "unknown_planner": (
        {"planner": "prm"},
        R.UNKNOWN_PLANNER,
        ["unknown planner", "'prm'", "rrt_connect"],
    ),
    "unknown_planner_case": ({"planner": "RRT"}, R.UNKNOWN_PLANNER, ["unknown planner", "'RRT'"]),
    # the robot's state
    "empty_start_no_joint_states": (
        {"start": []},
        R.NO_JOINT_STATE,
        ["start is empty", "/joint_states"],
    ),
    "execute_with_simulator_down": (
        {"execute": True},
        R.EXECUTION_FAILED,
        ["execution failed", "/iiwa/execute_trajectory", "simulator"],
    ),
}


def make_request(fields: dict) -> PlanPath.Request:
    """A valid seed_strict request (rrt_connect, seeded) with `fields` replaced."""
    values = {
        "planner": "rrt_connect",
        "start": STRICT.start.tolist(),
        "goal": STRICT.goal.tolist(),
        "seed": 7,
    }
    values.update(fields)
    request = PlanPath.Request()
    for key, value in values.items():
        if key == "rcm":
            request.rcm.point.x, request.rcm.point.y, request.rcm.point.z = map(
                float, value["point"]
            )
            n = request.rcm.outward_normal
            n.x, n.y, n.z = map(float, value["outward_normal"])
            request.rcm.tolerance = float(value["tolerance"])
            request.rcm.safety_radius = float(value["safety_radius"])
            request.rcm.max_tilt = float(value["max_tilt"])
        elif key == "goal_tip":
            request.goal_tip.x, request.goal_tip.y, request.goal_tip.z = map(float, value)
        else:
            setattr(request, key, value)
    return request


def _ros(domain_id: int | None = None):
    context = Context()
    rclpy.init(context=context, **({"domain_id": domain_id} if domain_id is not None else {}))
    node = rclpy.create_node(f"bad_input_{os.getpid()}_{time.monotonic_ns()}", context=context)
    return context, node


@pytest.fixture(scope="module")
def planner(tmp_path_factory):
    processes = Processes(tmp_path_factory.mktemp("bad_input_planner"))
    context, node = _ros()
    client = RcmPlannerClient(node=node)
    try:
        process = processes.start("planner_node", [str(executable("rcm_planner", "planner_node"))])
        processes.wait_for_plan_service(client, timeout=60)
        yield SimpleNamespace(process=process, client=client, processes=processes)
        assert process.poll() is None, "planner_node died:\n" + processes.log(process)
    finally:
        client.destroy()
        node.destroy_node()
        rclpy.shutdown(context=context)
        processes.stop_all()


def test_the_cases_are_at_least_thirty():
    assert len(CASES) + len(TRAJECTORY_CASES) >= 30


@pytest.mark.parametrize("case", list(CASES))
def test_bad_request_gets_its_code_and_names_the_field(planner, case):
    fields, code, needles = CASES[case]
    response = planner.client.call(make_request(fields), timeout=60)
    assert planner.process.poll() is None, "planner_node died:\n" + planner.processes.log(
        planner.process
    )
    assert not response.success
    assert response.error_code == code, f"{case}: code {response.error_code}: {response.message}"
    for needle in needles:
        assert needle in response.message, f"{case}: {needle!r} not in {response.message!r}"
    if code == R.EXECUTION_FAILED:  # planned, not executed: the plan is returned all the same
        assert len(response.trajectory.points) >= 2
    else:
        assert len(response.trajectory.points) == 0


def test_zero_normal_without_tilt_is_a_valid_constraint(planner):
    """Zero normal and max_tilt: on the patient body (the default scene) the body's surface normal
    at the port and the default max_tilt; without one, no orientation check."""
    response = planner.client.call(
        make_request({"rcm": _rcm(outward_normal=[0.0, 0.0, 0.0], max_tilt=0.0)}), timeout=60
    )
    assert response.success, response.message


def test_a_valid_request_still_succeeds_after_the_bad_ones(planner):
    response = planner.client.call(make_request({}), timeout=60)
    assert response.success and response.error_code == R.SUCCESS, response.message
    assert len(response.trajectory.points) >= 2
    np.testing.assert_allclose(response.trajectory.points[-1].positions, STRICT.goal, atol=1e-9)


# --- malformed goals sent to the simulator ------------------------------------------------------

INITIAL = load_problem("seed_strict").start.tolist()


def _point(t, positions, velocities=(), accelerations=()):
    seconds = math.floor(t) if math.isfinite(t) else 0
    duration = Duration(
        sec=int(seconds), nanosec=int(round((t - seconds) * 1e9)) if math.isfinite(t) else 0
    )
    return JointTrajectoryPoint(
        positions=list(positions),
        velocities=list(velocities),
        accelerations=list(accelerations),
        time_from_start=duration,
    )


def _trajectory(names=JOINT_NAMES, points=None):
    if points is None:
        points = [_point(0.5, INITIAL)]
    return JointTrajectory(joint_names=list(names), points=points)


# id: (message to /iiwa/joint_trajectory or /iiwa/joint_position_command, reason substrings)
TRAJECTORY_CASES = {
    "no_points": (_trajectory(points=[]), ["no points"]),
    "missing_joint": (
        _trajectory(names=JOINT_NAMES[:6], points=[_point(0.5, INITIAL[:6])]),
        ["joint names", "missing ['iiwa_joint_7']"],
    ),
    "unknown_joint": (_trajectory(names=list(JOINT_NAMES[:6]) + ["elbow"]), ["unknown ['elbow']"]),
    "duplicate_joint": (
        _trajectory(names=list(JOINT_NAMES[:6]) + [JOINT_NAMES[0]]),
        ["duplicate joint names"],
    ),
    "positions_short": (
        _trajectory(points=[_point(0.5, INITIAL[:5])]),
        ["point 0: positions: 5 values"],
    ),
    "positions_nan": (
        _trajectory(points=[_point(0.5, _replace(INITIAL, 1, NAN))]),
        ["point 0: positions", "not finite"],
    ),
    "positions_beyond_limit": (
        _trajectory(points=[_point(0.2, INITIAL), _point(0.5, _replace(INITIAL, 3, -2.5))]),
        ["point 1: positions", "iiwa_joint_4", "beyond its limits"],
    ),
    "times_not_increasing": (
        _trajectory(points=[_point(0.5, INITIAL), _point(0.5, INITIAL)]),
        ["point 1", "times must increase strictly"],
    ),
    "time_negative": (
        JointTrajectory(
            joint_names=list(JOINT_NAMES),
            points=[
                JointTrajectoryPoint(
                    positions=INITIAL, time_from_start=Duration(sec=-1, nanosec=0)
                )
            ],
        ),
        ["point 0", "negative"],
    ),
    "velocities_wrong_length": (
        _trajectory(points=[_point(0.5, INITIAL, velocities=[0.0] * 3)]),
        ["point 0: velocities: 3 values"],
    ),
    "accelerations_nan": (
        _trajectory(points=[_point(0.5, INITIAL, accelerations=[NAN] * 7)]),
        ["point 0: accelerations", "not finite"],
    ),
    "position_command_short": (
        Float64MultiArray(data=INITIAL[:4]),
        ["position command: 4 values, expected 7"],
    ),
    "position_command_inf": (
        Float64MultiArray(data=_replace(INITIAL, 0, INF)),
        ["position command", "not finite"],
    ),
    "position_command_beyond_limit": (
        Float64MultiArray(data=_replace(INITIAL, 1, 2.5)),
        ["position command", "iiwa_joint_2", "beyond its limits"],
    ),
}


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """sim_node in a DDS domain of its own (the planner's domain has to stay without
    /joint_states)."""
    domain = (int(os.environ["ROS_DOMAIN_ID"]) + 37) % 200 + 1
    processes = Processes(tmp_path_factory.mktemp("bad_input_sim"))
    context, node = _ros(domain)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        process = processes.start(
            "sim_node",
            [str(executable("iiwa_sim", "sim_node"))],
            env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
        )
        statuses, states = [], []
        node.create_subscription(
            TrajectoryStatus,
            "/iiwa/trajectory_status",
            lambda m: statuses.append(status_dict(m)),
            LATCHED,
        )
        node.create_subscription(JointState, "/joint_states", states.append, 10)
        publishers = {
            JointTrajectory: node.create_publisher(JointTrajectory, "/iiwa/joint_trajectory", 10),
            Float64MultiArray: node.create_publisher(
                Float64MultiArray, "/iiwa/joint_position_command", 10
            ),
        }
        world = SimpleNamespace(
            process=process,
            processes=processes,
            executor=executor,
            statuses=statuses,
            states=states,
            publishers=publishers,
        )
        spin_until(
            world,
            lambda: (
                states
                and statuses
                and all(p.get_subscription_count() for p in publishers.values())
            ),
            60,
            "the simulator's /joint_states, status and subscriptions",
        )
        yield world
        assert process.poll() is None, "sim_node died:\n" + processes.log(process)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        processes.stop_all()


def spin_until(world, condition, timeout, what):
    deadline = time.monotonic() + timeout
    while not condition():
        assert world.process.poll() is None, (
            f"died while waiting for {what}:\n" + world.processes.log(world.process)
        )
        assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
        world.executor.spin_once(timeout_sec=0.05)


def _send_and_wait(sim, message, timeout=20):
    last_id = max(s["id"] for s in sim.statuses)
    sim.publishers[type(message)].publish(message)
    spin_until(
        sim,
        lambda: any(
            s["id"] > last_id and s["state"] in ("rejected", "succeeded") for s in sim.statuses
        ),
        timeout,
        "the simulator's status for the goal",
    )
    return next(
        s for s in sim.statuses if s["id"] > last_id and s["state"] in ("rejected", "succeeded")
    )


def _position(state):
    return np.array([state.position[list(state.name).index(n)] for n in JOINT_NAMES])


@pytest.mark.parametrize("case", list(TRAJECTORY_CASES))
def test_malformed_goal_is_rejected_by_the_simulator_with_the_reason(sim, case):
    message, needles = TRAJECTORY_CASES[case]
    before = _position(sim.states[-1])
    status = _send_and_wait(sim, message)
    assert status["state"] == "rejected", status
    for needle in needles:
        assert needle in status["reason"], f"{case}: {needle!r} not in {status['reason']!r}"
    count = len(sim.states)
    spin_until(sim, lambda: len(sim.states) > count + 5, 20, "more joint states")
    assert np.abs(_position(sim.states[-1]) - before).max() < 1e-3, (
        "a rejected goal moved the robot"
    )


def test_a_valid_trajectory_still_succeeds_after_the_malformed_ones(sim):
    target = (np.array(INITIAL) + 0.05).tolist()
    status = _send_and_wait(
        sim, _trajectory(points=[_point(0.0, INITIAL), _point(0.5, target)]), timeout=30
    )
    assert status["state"] == "succeeded", status
    # (the joint states queued before the status may still be on their way: wait for one at the
    # target)
    spin_until(
        sim,
        lambda: np.abs(_position(sim.states[-1]) - target).max() < 1e-3,
        10,
        "joint states at the target",
    )


HOME = load_problem("seed_patient").home.tolist()
INSERTION_CASES = {
    "negative_depth": ({"insertion_depth": -0.1}, R.INVALID_REQUEST, ["insertion_depth", "-0.1"]),
    "nan_approach_distance": (
        {"approach_distance": NAN},
        R.INVALID_REQUEST,
        ["approach_distance"],
    ),
    "start_already_inside": (
        {"start": STRICT.start.tolist()},
        R.INVALID_START,
        ["already through the port"],
    ),
    "start_short": ({"start": HOME[:5]}, R.INVALID_START, ["start", "7 joint angles"]),
    "port_off_the_body": (
        {"rcm": _rcm(point=[0.9, 0.9, 0.5])},
        R.INVALID_REQUEST,
        ["rcm.point", "not on the surface"],
    ),
    "goal_tip_nan": ({"goal_tip": [NAN, 0.1, 0.2]}, R.INVALID_GOAL, ["goal_tip", "finite"]),
    "retract_from_outside": (
        {"retract": True},
        R.INVALID_START,
        ["retraction", "through the port"],
    ),
    "unknown_planner": ({"planner": "prm"}, R.UNKNOWN_PLANNER, ["prm"]),
    "empty_start_no_joint_states": (
        {"start": []},
        R.NO_JOINT_STATE,
        ["start is empty", "/joint_states"],
    ),
    "execute_with_simulator_down": (
        {"execute": True},
        R.EXECUTION_FAILED,
        ["execution failed", "simulator"],
    ),
}


def make_insertion_request(fields: dict) -> PlanInsertion.Request:
    """A valid insertion from the home pose (short approach and depth, seeded) with `fields`
    replaced."""
    values = {
        "start": HOME,
        "approach_distance": 0.02,
        "insertion_depth": 0.03,
        "seed": 7,
        **fields,
    }
    request = PlanInsertion.Request()
    for key, value in values.items():
        if key == "rcm":
            request.rcm = make_request({"rcm": value}).rcm
        elif key == "goal_tip":
            request.goal_tip.x, request.goal_tip.y, request.goal_tip.z = map(float, value)
        else:
            setattr(request, key, value)
    return request


@pytest.mark.parametrize("case", list(INSERTION_CASES))
def test_bad_insertion_request_over_dds_gets_its_code(planner, case):
    fields, code, needles = INSERTION_CASES[case]
    response = planner.client.call(make_insertion_request(fields), timeout=60)
    assert planner.process.poll() is None, "planner_node died:\n" + planner.processes.log(
        planner.process
    )
    assert not response.success and response.error_code == code, (
        f"{case}: {response.error_code}: {response.message}"
    )
    for needle in needles:
        assert needle in response.message, f"{case}: {needle!r} not in {response.message!r}"
    assert response.port_crossing_time == -1.0 or code == R.EXECUTION_FAILED


def test_a_valid_insertion_over_dds_succeeds_after_the_bad_ones(planner):
    response = planner.client.call(make_insertion_request({}), timeout=60)
    assert response.success, response.message
    assert (
        list(response.phase_names) == ["approach", "insertion"]
        and response.port_crossing_time > 0.0
    )

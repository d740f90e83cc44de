"""Insertion and retraction through the port (core.insertion, /rcm_planner/plan_insertion)."""

import math
import time

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from rcm_msgs.srv import PlanInsertion
from rcm_planner.bringup import executable
from rcm_planner.client import RcmPlannerClient
from rcm_planner.core import (
    ErrorCode,
    PlanRequest,
    RcmConstraint,
    RcmPlanner,
    body_entry_violation,
    tool_geometry,
)
from rcm_planner.core.ik import solve_tip_ik
from rcm_planner.core.insertion import InsertionPlanner, InsertionRequest

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
PLANNER = RcmPlanner()
PROBLEM = PLANNER.problem
PORT = PROBLEM.constraint
BODY = PLANNER.patient
INSERTION = InsertionPlanner(PLANNER)
SETTINGS = PLANNER.settings


def tips(positions):
    data = PLANNER.robot.create_data()
    return np.array([data.tool(q)[1] for q in positions])


def assert_only_through_the_port(positions, what, constraint=None):
    on_axis = PLANNER.checker(constraint and PLANNER.request_constraint(constraint), "on_axis")
    data = PLANNER.robot.create_data()
    for i, q in enumerate(positions):
        violation = body_entry_violation(on_axis, q, data)
        assert not violation, f"{what}, configuration {i}: {violation}"


@pytest.fixture(scope="module")
def inserted():
    result = INSERTION.plan(InsertionRequest(start=PROBLEM.home, seed=1))
    assert result.success, result.message
    return result


def test_default_scene_puts_the_port_on_the_patient_body():
    assert (
        PLANNER.settings.problem == "seed_patient"
        and BODY is not None
        and BODY.kind == "ellipsoid"
    )
    assert abs(BODY.depth_value(PORT.point) - 1.0) < 1e-5  # the centre is given to the micrometre
    assert BODY.surface_normal(PORT.point) @ PORT.outward_normal > math.cos(math.radians(0.1))
    outside = PLANNER.checker(None, "outside")
    assert outside.check(PROBLEM.home).ok, outside.check(PROBLEM.home).message()
    report = outside.check(PROBLEM.start)  # the seed's start has the needle inside the torso
    assert not report.ok and "torso" in report.message()
    assert PLANNER.checker().check(PROBLEM.start).ok


def test_insertion_phases_line_speed_and_rcm(inserted):
    trajectory = inserted.trajectory
    assert inserted.phase_names == ["approach", "insertion"]
    assert inserted.phase_starts[0] == 0.0 and inserted.phase_starts[1] > 0.0
    assert np.allclose(trajectory.positions[0], PROBLEM.home)
    assert np.allclose(inserted.axis, -PORT.outward_normal)  # the normal is reachable: no tilt
    approach_pose = trajectory.positions[
        int(np.searchsorted(trajectory.times, inserted.phase_starts[1]))
    ]
    assert (
        np.linalg.norm(approach_pose - PROBLEM.home) < 1.0
    )  # the posture nearby, not a flipped wrist
    tip = tips(trajectory.positions)
    begin = int(np.searchsorted(trajectory.times, inserted.phase_starts[1]))
    line = tip[begin:] - PORT.point
    along = line @ inserted.axis
    off_line = np.linalg.norm(line - np.outer(along, inserted.axis), axis=1)
    assert off_line.max() < 1e-5, (
        off_line.max()
    )  # straight along the axis (spline between IK points)
    assert (
        abs(along[0] + SETTINGS.approach_distance) < 1e-6
        and abs(along[-1] - SETTINGS.insertion_depth) < 1e-6
    )
    assert np.all(np.diff(along) >= -1e-9)  # never backwards
    speed = np.linalg.norm(np.diff(tip[begin:], axis=0), axis=1) / np.diff(
        trajectory.times[begin:]
    )
    assert speed.max() <= SETTINGS.insertion_speed * 1.01, speed.max()
    duration = trajectory.times[-1] - inserted.phase_starts[1]
    assert (
        duration
        >= (SETTINGS.approach_distance + SETTINGS.insertion_depth) / SETTINGS.insertion_speed
    )
    limit = PLANNER.robot.velocity_limit * SETTINGS.velocity_scale
    assert np.all(np.abs(trajectory.velocities) <= limit * 1.01)
    first, last = inserted.through_port
    assert along[first - begin] > 0.0 >= along[first - begin - 1] and last == len(trajectory.times)
    assert inserted.port_crossing_time == pytest.approx(trajectory.times[first])
    assert inserted.metrics.max_rcm_error < 1e-6  # the axis runs through the port itself
    assert_only_through_the_port(trajectory.positions, "insertion")


def test_insertion_continues_under_the_rcm_and_retracts_the_same_way(inserted):
    goal_tip = PORT.point + 0.08 * inserted.axis + np.array([0.02, -0.01, 0.0])
    result = INSERTION.plan(InsertionRequest(start=PROBLEM.home, goal_tip=goal_tip, seed=1))
    assert result.success, result.message
    assert result.phase_names == ["approach", "insertion", "rcm_motion"]
    assert np.linalg.norm(tips(result.trajectory.positions[-1:])[0] - goal_tip) < 1e-5
    assert result.metrics.max_rcm_error <= PORT.tolerance
    assert_only_through_the_port(result.trajectory.positions, "insertion + RCM motion")

    back = INSERTION.plan(
        InsertionRequest(
            start=result.trajectory.positions[-1], retract=True, goal=PROBLEM.home, seed=1
        )
    )
    assert back.success, back.message
    assert back.phase_names == ["retraction", "departure"]
    assert np.allclose(back.trajectory.positions[-1], PROBLEM.home, atol=1e-6)
    retraction_end = int(np.searchsorted(back.trajectory.times, back.phase_starts[1]))
    out = tips(back.trajectory.positions[retraction_end : retraction_end + 1])[0]
    assert BODY.depth_value(out) > 1.0
    # The needle leaves along its own axis: the tip ends approach_distance outside, on that axis.
    assert np.linalg.norm(out - PORT.point) == pytest.approx(
        SETTINGS.approach_distance, abs=PORT.tolerance
    )
    assert back.through_port[0] == 0 and back.port_crossing_time > 0.0
    assert_only_through_the_port(back.trajectory.positions, "retraction")


def test_retraction_turns_the_needle_about_the_port_when_its_own_axis_is_out_of_reach():
    # Pulling straight out along this needle's axis would stretch the elbow beyond the arm's reach.
    start = np.array(
        [
            0.658841305115,
            0.571382130647,
            -0.12361847774,
            -0.416009272431,
            0.05596273645,
            1.547342730632,
            -0.260891457766,
        ]
    )
    assert PLANNER.checker().check(start).ok
    result = INSERTION.plan(InsertionRequest(start=start, retract=True, seed=5))
    assert result.success, result.message
    assert result.phase_names == ["rcm_motion", "retraction"]
    assert result.through_port[0] == 0 and result.port_crossing_time > result.phase_starts[1]
    assert result.metrics.max_rcm_error <= PORT.tolerance
    assert BODY.depth_value(tips(result.trajectory.positions[-1:])[0]) > 1.0
    assert_only_through_the_port(result.trajectory.positions, "turned retraction")


def test_port_crossing_check_rejects_entering_beside_the_port():
    """A needle whose axis passes within the tolerance of the port but, tilted, enters the body
    further than the tolerance from it, fails port_crossing (not rcm)."""
    inward = -PORT.outward_normal
    side = np.cross(inward, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    tilt = math.radians(55.0)
    axis = math.cos(tilt) * inward + math.sin(tilt) * side
    shifted = RcmConstraint(
        point=PORT.point
        + 0.008 * np.cross(axis, np.cross(side, axis)) / np.linalg.norm(np.cross(side, axis)),
        tolerance=0.01,
    )
    # Axis through a point 8 mm from the port, tilted 55 deg: the tip IK on that point.
    checker = PLANNER.checker(None, "on_axis")
    aimed = type(checker)(checker.robot, shifted, checker.settings, ())
    ik = solve_tip_ik(
        aimed, shifted.point + 0.08 * axis, [PROBLEM.start], np.random.default_rng(3)
    )
    assert ik.q is not None, ik.reason
    report = PLANNER.checker().check(ik.q)
    assert report.get("rcm").ok and report.get("rcm").value == pytest.approx(0.008, abs=1e-3)
    assert not report.get("port_crossing").ok, report.get("port_crossing")
    assert "enters the body" in body_entry_violation(PLANNER.checker(None, "on_axis"), ik.q)


def test_insertion_tilts_the_axis_when_the_normal_is_not_reachable():
    """A port on the torso's flank towards the robot: along its inward normal the approach pose
    fails, a tilted axis (a ring of 15 deg steps, within max_tilt) works."""
    point = _surface_point([-0.83, -0.04, 0.557])
    normal = BODY.surface_normal(point)
    port = RcmConstraint(point=point, tolerance=0.01)
    result = INSERTION.plan(InsertionRequest(start=PROBLEM.home, constraint=port, seed=1))
    assert result.success, result.message
    tilt = math.degrees(math.acos(float(result.axis @ -normal)))
    assert 14.9 < tilt <= math.degrees(PORT.max_tilt) + 1e-6, tilt
    assert_only_through_the_port(result.trajectory.positions, "tilted insertion", port)


def _surface_point(direction):
    direction = np.asarray(direction, dtype=float)
    return BODY.shape.center + direction / BODY.depth_value(BODY.shape.center + direction)


BAD = {
    "negative_depth": (
        {"insertion_depth": -0.1},
        ErrorCode.INVALID_REQUEST,
        ["insertion_depth", "-0.1"],
    ),
    "depth_beyond_safety_sphere": (
        {"insertion_depth": 0.3},
        ErrorCode.INVALID_REQUEST,
        ["insertion_depth", "safety sphere"],
    ),
    "negative_approach": (
        {"approach_distance": -0.01},
        ErrorCode.INVALID_REQUEST,
        ["approach_distance"],
    ),
    "approach_too_far": (
        {"approach_distance": 0.8},
        ErrorCode.INVALID_REQUEST,
        ["approach_distance", "0.5"],
    ),
    "nan_depth": ({"insertion_depth": math.nan}, ErrorCode.INVALID_REQUEST, ["insertion_depth"]),
    "start_inside": (
        {"start": PROBLEM.start},
        ErrorCode.INVALID_START,
        ["already through the port", "retract"],
    ),
    "start_in_table": (
        {"start": np.array([0.6, 0.3, 0, -1.3, 0, 1.0, 0])},
        ErrorCode.INVALID_START,
        ["start", "table"],
    ),
    "port_off_the_body": (
        {"constraint": RcmConstraint(point=[0.9, 0.9, 0.5], tolerance=0.01)},
        ErrorCode.INVALID_REQUEST,
        ["rcm.point", "not on the surface", "torso"],
    ),
    "port_unreachable": (
        {"constraint": RcmConstraint(point=_surface_point([0.6, 0.6, 0.5]), tolerance=0.01)},
        ErrorCode.PORT_UNREACHABLE,
        ["port unreachable", "insertion axes", "approach pose"],
    ),
    # The needle pierces the torso away from the port: no way out to an approach.
    "approach_blocked_by_the_body": (
        {"start": np.array([0.6, -0.2, 0.0, -1.9, 0.0, 0.2, 0.0])},
        ErrorCode.INVALID_START,
        ["in the patient body 'torso'", "not through the port", "torso / needle_1"],
    ),
    "unknown_planner": ({"planner": "prm"}, ErrorCode.UNKNOWN_PLANNER, ["prm", "rrt_connect"]),
    "retract_from_outside": (
        {"retract": True},
        ErrorCode.INVALID_START,
        ["retraction", "through the port"],
    ),
    "retract_with_goal_tip": (
        {"retract": True, "start": PROBLEM.start, "goal_tip": PORT.point},
        ErrorCode.INVALID_REQUEST,
        ["goal_tip", "retraction"],
    ),
    "retract_to_a_goal_inside": (
        {"retract": True, "start": PROBLEM.start, "goal": PROBLEM.goal},
        ErrorCode.INVALID_GOAL,
        ["goal", "torso"],
    ),
    "short_start": ({"start": np.zeros(6)}, ErrorCode.INVALID_START, ["start", "7 joint angles"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_insertion_requests_get_clear_errors(case):
    fields, code, words = BAD[case]
    result = INSERTION.plan(InsertionRequest(**{"start": PROBLEM.home, "seed": 1, **fields}))
    assert not result.success and result.code == code, (result.code, result.message)
    for word in words:
        assert word in result.message, result.message


# -- over DDS, executed in the simulator
# -------------------------------------------------------------
def spin_for(executor, seconds):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def test_executed_insertion_and_retraction_enter_the_body_only_through_the_port(
    processes, ros_node
):
    home = ",".join(str(v) for v in PROBLEM.home)
    sim = processes.start(
        "sim",
        [
            str(executable("iiwa_sim", "sim_node")),
            "--ros-args",
            "-p",
            f"initial_positions:=[{home}]",
            "-p",
            f"problem:={PLANNER.settings.problem}",
        ],
    )
    planner = processes.start("planner", [str(executable("rcm_planner", "planner_node"))])
    client = RcmPlannerClient(node=ros_node)
    processes.wait_for_plan_service(client, timeout=60)
    states = []
    ros_node.create_subscription(JointState, "/joint_states", states.append, 100)
    deadline = time.monotonic() + 20
    while not states:
        assert time.monotonic() < deadline, "no /joint_states"
        client._executor.spin_once(timeout_sec=0.05)
    names = list(PLANNER.robot.joint_names)

    def measured(since):
        return np.array(
            [[s.position[list(s.name).index(n)] for n in names] for s in states[since:]]
        )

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
    inserting = measured(before)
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

    before = len(states)
    response = client.plan_insertion(retract=True, approach_distance=0.02, seed=3, execute=True)
    assert response.success, response.message
    assert list(response.phase_names) == ["retraction"]
    spin_for(client._executor, 0.3)
    retracting = measured(before)
    assert_only_through_the_port(retracting, "executed retraction")
    out = data.tool(retracting[-1])[1]
    assert BODY.depth_value(out) > 1.0 and np.linalg.norm(out - PORT.point) == pytest.approx(
        0.02, abs=2e-3
    )

    # The patient and the table are in the (latched) markers, as the simulator's scene shows them.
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
    assert "scene: table, torso" in processes.log(sim)
    for process in (sim, planner):
        assert process.poll() is None, processes.log(process)


def test_plan_path_from_outside_the_body_points_to_the_insertion_service():
    result = PLANNER.plan(PlanRequest(start=PROBLEM.home, goal=PROBLEM.goal, seed=1))
    assert result.code == ErrorCode.INVALID_START and "plan_insertion" in result.message, (
        result.message
    )


def test_port_checks_need_the_tilt_check():
    from dataclasses import replace

    from rcm_planner.core import ValidityChecker

    with pytest.raises(ValueError, match="checks.orientation must be on"):
        ValidityChecker(
            PLANNER.robot, PORT, replace(PLANNER.checks, orientation=False), PROBLEM.obstacles
        )


def test_rcm_check_reports_the_needle_modes():
    import subprocess

    from rcm_planner.bringup import executable

    rcm = str(executable("rcm_planner", "rcm"))
    outside = subprocess.run(
        [rcm, "check", "--problem", "seed_patient", "--needle", "outside"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        outside.returncode == 0
        and "(needle outside)" in outside.stdout
        and "torso" in outside.stdout
    ), outside
    inside = subprocess.run(
        [
            rcm,
            "check",
            "--problem",
            "seed_patient",
            "--needle",
            "outside",
            "--q",
            *map(str, PROBLEM.start),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        inside.returncode == 1
        and "FAIL obstacles" in inside.stdout
        and "torso / needle_1" in inside.stdout
    )
    through = subprocess.run(
        [rcm, "check", "--problem", "seed_patient"], capture_output=True, text=True, timeout=60
    )
    assert (
        through.returncode == 0
        and "port_crossing" in through.stdout
        and "tip_in_body" in through.stdout
    )


@pytest.mark.parametrize(
    "entry",
    [
        {
            "name": "b",
            "type": "box",
            "center": [0.8, 0.6, 0.3],
            "size": [0.4, 0.6, 0.3],
            "rpy": [0.2, -0.1, 0.5],
        },
        {
            "name": "e",
            "type": "ellipsoid",
            "center": [0.8, 0.6, 0.3],
            "radii": [0.2, 0.3, 0.15],
            "rpy": [0.0, 0.3, 0.2],
        },
        {"name": "s", "type": "sphere", "center": [0.8, 0.6, 0.3], "radius": 0.2},
    ],
)
def test_patient_body_gauge_and_line_entry_match_sampling(entry):
    """Every patient shape: the closed-form entry point of a segment is where sampling along it
    first finds the gauge below 1, and the gauge changes no faster than depth_rate."""
    from rcm_planner.core.obstacles import parse_obstacles

    (body,) = parse_obstacles([{**entry, "role": "patient"}])
    rng = np.random.default_rng(2)
    for _ in range(60):
        base, tip = (
            body.shape.center + rng.uniform(-0.6, 0.6, 3),
            body.shape.center + rng.uniform(-0.3, 0.3, 3),
        )
        along = np.linspace(0.0, 1.0, 2001)
        inside = [body.depth_value(base + s * (tip - base)) < 1.0 for s in along]
        found = body.entry(base, tip)
        if not any(inside):
            assert found is None
            continue
        first = base + along[inside.index(True)] * (tip - base)
        assert (
            found is not None
            and np.linalg.norm(found - first) <= np.linalg.norm(tip - base) / 2000 + 1e-9
        )
        x, y = base, base + rng.normal(0, 0.01, 3)
        assert (
            abs(body.depth_value(x) - body.depth_value(y))
            <= body.depth_rate * np.linalg.norm(x - y) + 1e-12
        )

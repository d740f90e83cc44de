"""Insertion and retraction through the port planned offline (core.insertion): the phases, the
straight line and its speed, the RCM, retraction, tilted axes and bad requests."""

import math

import numpy as np
import pytest
from insertion_helpers import (
    BODY,
    INSERTION,
    PLANNER,
    PORT,
    PROBLEM,
    SETTINGS,
    assert_only_through_the_port,
    tips,
)

from rcm_planner.core import ErrorCode, PlanRequest, RcmConstraint
from rcm_planner.core.insertion import InsertionRequest


@pytest.fixture(scope="module")
def inserted():
    result = INSERTION.plan(InsertionRequest(start=PROBLEM.home, seed=1))
    assert result.success, result.message
    return result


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


def test_plan_path_from_outside_the_body_points_to_the_insertion_service():
    result = PLANNER.plan(PlanRequest(start=PROBLEM.home, goal=PROBLEM.goal, seed=1))
    assert result.code == ErrorCode.INVALID_START and "plan_insertion" in result.message, (
        result.message
    )

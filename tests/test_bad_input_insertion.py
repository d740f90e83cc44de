"""Bad plan_insertion requests over DDS to one planner_node (the planner_alone fixture: no
simulator in its domain): each gets its error code and a message naming what is wrong, and a valid
insertion still succeeds afterwards."""

import pytest
from bad_requests import NAN, STRICT, R, make_request, rcm_fields, robot_state_cases

from rcm_msgs.srv import PlanInsertion
from rcm_planner.core import load_problem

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
        {"rcm": rcm_fields(point=[0.9, 0.9, 0.5])},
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
    **robot_state_cases(),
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
def test_bad_insertion_request_over_dds_gets_its_code(planner_alone, case):
    fields, code, needles = INSERTION_CASES[case]
    response = planner_alone.answer(make_insertion_request(fields))
    assert not response.success and response.error_code == code, (
        f"{case}: {response.error_code}: {response.message}"
    )
    for needle in needles:
        assert needle in response.message, f"{case}: {needle!r} not in {response.message!r}"
    assert response.port_crossing_time == -1.0 or code == R.EXECUTION_FAILED


def test_a_valid_insertion_over_dds_succeeds_after_the_bad_ones(planner_alone):
    response = planner_alone.client.call(make_insertion_request({}), timeout=60)
    assert response.success, response.message
    assert (
        list(response.phase_names) == ["approach", "insertion"]
        and response.port_crossing_time > 0.0
    )

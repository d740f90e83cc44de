"""Bad plan_path requests over DDS to one planner_node (the planner_alone fixture: no simulator
in its domain, so "no /joint_states" and "execute while the simulator is down" are real).

Every bad request (bad_requests.CASES) gets its specific error code and a message naming the field;
no request crashes the node, and afterwards a valid request still succeeds.

Unwritable bag paths are covered over DDS by tests/test_recorder.py
(test_bad_path_and_full_disk_give_clear_errors_and_the_node_serves_on) and offline by
tests/test_bag_writer.py (test_writer_refuses_existing_unwritable_and_bad_settings).
"""

import numpy as np
import pytest
from bad_requests import CASES, STRICT, R, make_request, rcm_fields


@pytest.mark.parametrize("case", list(CASES))
def test_bad_request_gets_its_code_and_names_the_field(planner_alone, case):
    fields, code, needles = CASES[case]
    response = planner_alone.answer(make_request(fields))
    assert not response.success
    assert response.error_code == code, f"{case}: code {response.error_code}: {response.message}"
    for needle in needles:
        assert needle in response.message, f"{case}: {needle!r} not in {response.message!r}"
    if code == R.EXECUTION_FAILED:  # planned, not executed: the plan is returned all the same
        assert len(response.trajectory.points) >= 2
    else:
        assert len(response.trajectory.points) == 0


def test_zero_normal_without_tilt_is_a_valid_constraint(planner_alone):
    """Zero normal and max_tilt: on the patient body (the default scene) the body's surface normal
    at the port and the default max_tilt; without one, no orientation check."""
    response = planner_alone.client.call(
        make_request({"rcm": rcm_fields(outward_normal=[0.0, 0.0, 0.0], max_tilt=0.0)}), timeout=60
    )
    assert response.success, response.message


def test_a_valid_request_still_succeeds_after_the_bad_ones(planner_alone):
    response = planner_alone.client.call(make_request({}), timeout=60)
    assert response.success and response.error_code == R.SUCCESS, response.message
    assert len(response.trajectory.points) >= 2
    np.testing.assert_allclose(response.trajectory.points[-1].positions, STRICT.goal, atol=1e-9)

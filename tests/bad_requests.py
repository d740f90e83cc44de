"""Plan requests for the bad-input tests over DDS: a valid seed_strict request with some fields
replaced (make_request), and the bad plan_path requests with the error code and the message
substrings each must get (CASES)."""

import math

from rcm_msgs.srv import PlanPath
from rcm_planner.core import load_problem

R = PlanPath.Response
STRICT = load_problem("seed_strict")
C = STRICT.constraint
NAN, INF = math.nan, math.inf
INWARD = -C.outward_normal


def replaced(values, index, value):
    values = list(map(float, values))
    values[index] = value
    return values


def _shifted_goal():
    goal = STRICT.goal.copy()
    goal[0] += 0.05  # 40 mm off the RCM
    return goal.tolist()


def rcm_fields(**fields):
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


def robot_state_cases() -> dict:
    """The cases about the robot's state, for both services (no simulator in the domain): an
    empty start, and execute=true (which checks the start against the arm before planning)."""
    return {
        "empty_start_no_joint_states": (
            {"start": []},
            R.NO_JOINT_STATE,
            ["start is empty", "/joint_states"],
        ),
        "execute_with_simulator_down": (
            {"execute": True},
            R.NO_JOINT_STATE,
            ["/joint_states", "simulator"],
        ),
    }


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
    "start_nan": ({"start": replaced(STRICT.start, 2, NAN)}, R.INVALID_START, ["start", "finite"]),
    "start_inf": ({"start": replaced(STRICT.start, 0, INF)}, R.INVALID_START, ["start", "finite"]),
    "goal_nan": ({"goal": replaced(STRICT.goal, 6, NAN)}, R.INVALID_GOAL, ["goal", "finite"]),
    "goal_minus_inf": (
        {"goal": replaced(STRICT.goal, 3, -INF)},
        R.INVALID_GOAL,
        ["goal", "finite"],
    ),
    "start_beyond_limit": (
        {"start": replaced(STRICT.start, 0, 3.0)},
        R.INVALID_START,
        ["start", "iiwa_joint_1", "outside"],
    ),
    "goal_beyond_limit": (
        {"goal": replaced(STRICT.goal, 6, -3.1)},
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
        {"rcm": rcm_fields(tolerance=-0.01)},
        R.INVALID_REQUEST,
        ["rcm.tolerance", "-0.01"],
    ),
    "tolerance_nan": (
        {"rcm": rcm_fields(tolerance=NAN)},
        R.INVALID_REQUEST,
        ["rcm.tolerance", "nan"],
    ),
    "tolerance_5m": (
        {"rcm": rcm_fields(tolerance=5.0)},
        R.INVALID_REQUEST,
        ["rcm.tolerance", "5.0"],
    ),
    "point_nan": (
        {"rcm": rcm_fields(point=[0.6, NAN, 0.4])},
        R.INVALID_REQUEST,
        ["rcm.point", "finite"],
    ),
    "normal_inf": (
        {"rcm": rcm_fields(outward_normal=[0.0, INF, 0.0])},
        R.INVALID_REQUEST,
        ["rcm.outward_normal", "finite"],
    ),
    "normal_not_unit": (
        {"rcm": rcm_fields(outward_normal=[0.0, 0.0, 2.0])},
        R.INVALID_REQUEST,
        ["rcm.outward_normal", "unit", "norm is 2"],
    ),
    "normal_almost_unit": (
        {"rcm": rcm_fields(outward_normal=[0.0, 0.6, 0.7])},
        R.INVALID_REQUEST,
        ["rcm.outward_normal", "unit"],
    ),
    "normal_zero_with_max_tilt": (
        {"rcm": rcm_fields(outward_normal=[0.0, 0.0, 0.0])},
        R.INVALID_REQUEST,
        ["rcm.max_tilt", "rcm.outward_normal", "zero"],
    ),
    "safety_radius_negative": (
        {"rcm": rcm_fields(safety_radius=-0.1)},
        R.INVALID_REQUEST,
        ["rcm.safety_radius"],
    ),
    "safety_radius_nan": (
        {"rcm": rcm_fields(safety_radius=NAN)},
        R.INVALID_REQUEST,
        ["rcm.safety_radius"],
    ),
    "max_tilt_beyond_90deg": (
        {"rcm": rcm_fields(max_tilt=2.0)},
        R.INVALID_REQUEST,
        ["rcm.max_tilt", "2.0"],
    ),
    "point_in_base_capsule": (
        {"rcm": rcm_fields(point=[0.02, -0.03, 0.05])},
        R.INVALID_REQUEST,
        ["rcm.point", "inside the robot base", "iiwa_link_0"],
    ),
    "point_near_base_axis_below_shoulder": (
        {"rcm": rcm_fields(point=[0.1, 0.05, 0.3])},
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
    **robot_state_cases(),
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

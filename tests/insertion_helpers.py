"""The default scene's planner (seed_patient: the port on the torso) that the insertion tests
share, the needle tip along a path, and the check that a path enters the body only through the
port."""

import numpy as np

from rcm_planner.core import RcmPlanner, body_entry_violation
from rcm_planner.core.insertion import InsertionPlanner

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

"""`rcm inspect`'s EXCEEDED lines: each run of consecutive judged joint states (with the needle
through the port) whose RCM error is beyond the tolerance of the port they were judged against."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import sessions
from .sessions import PLAN_INFO


@dataclass
class Exceedance:
    trajectory: int | None  # its number in the report (from 1); None: the bag has no trajectory
    start: float  # s since the trajectory's start (without one: since the first joint state)
    end: float  # s, the last joint state of the run
    max_error: float  # m
    tolerance: float  # m
    joint_states: int


def runs(trajectory: int | None, since, errors, tolerance: float) -> list[Exceedance]:
    """The runs of `errors` [m] (of consecutive joint states at `since` [s]) beyond `tolerance`."""
    errors = np.asarray(errors)
    beyond = np.concatenate(([False], errors > tolerance, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(beyond)).reshape(-1, 2)  # [first, past the last) of each run
    return [
        Exceedance(
            trajectory,
            float(since[first]),
            float(since[end - 1]),
            float(np.max(errors[first:end])),
            tolerance,
            int(end - first),
        )
        for first, end in edges
    ]


def line(exceedance: Exceedance, trajectories: list[sessions.Executed]) -> str:
    """E.g. `EXCEEDED 1.505-1.595 s into trajectory 1 (insertion, rrt_connect): RCM error max
    13.437 mm > tolerance 10.00 mm by 3.437 mm (10 joint states)`."""
    when = f"{exceedance.start:.3f}-{exceedance.end:.3f} s"
    if exceedance.trajectory is None:
        when += " after the first joint state (no trajectory)"
    else:
        plan = trajectories[exceedance.trajectory - 1].plan
        named = [plan.kind, plan.planner] if plan else [f"no plan on {PLAN_INFO}"]
        when += f" into trajectory {exceedance.trajectory} ({', '.join(filter(None, named))})"
    error, tolerance = exceedance.max_error * 1e3, exceedance.tolerance * 1e3
    return (
        f"EXCEEDED {when}: RCM error max {error:.3f} mm > tolerance {tolerance:.2f} mm by "
        f"{error - tolerance:.3f} mm ({exceedance.joint_states} joint "
        f"state{'s' * (exceedance.joint_states > 1)})"
    )

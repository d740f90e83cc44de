"""Planning problems (scene, constraint, checks, start, goal) as the planner uses them, built from
the description's problem files (iiwa_needle_description.problems: problems/*.yaml)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from iiwa_needle_description import (
    ProblemError,
    available_problems,
    load_problem_file,
    problem_path,
)

from .checks import CheckSettings
from .constraint import ConstraintError, RcmConstraint
from .obstacles import Obstacle

__all__ = ["Problem", "ProblemError", "available_problems", "load_problem", "problem_path"]


@dataclass(frozen=True)
class Problem:
    name: str
    constraint: RcmConstraint
    checks: CheckSettings
    start: np.ndarray  # rad
    goal: np.ndarray  # rad
    start_raw: np.ndarray | None = None  # the seed's values before projection onto the RCM, rad
    goal_raw: np.ndarray | None = None
    goal_tolerance: float = 0.005  # rad, joint-space L2
    max_iterations: int = 300
    obstacles: tuple[Obstacle, ...] = ()
    home: np.ndarray | None = None  # rad: a pose with the needle outside the body (insertions)


def load_problem(name_or_path: str | os.PathLike) -> Problem:
    """A problem by name (iiwa_needle_description's problems/<name>.yaml, e.g. 'seed_strict') or by
    path; raises ProblemError naming the file and the field."""
    raw = load_problem_file(name_or_path)
    try:
        constraint = RcmConstraint.from_dict(raw.rcm)
        checks = CheckSettings.from_dict(raw.checks)
    except (ConstraintError, TypeError, ValueError) as error:
        raise ProblemError(f"{raw.path}: {error}") from None
    return Problem(
        name=raw.name,
        constraint=constraint,
        checks=checks,
        start=raw.start.q,
        goal=raw.goal.q,
        start_raw=raw.start.raw,
        goal_raw=raw.goal.raw,
        goal_tolerance=raw.goal_tolerance,
        max_iterations=raw.max_iterations,
        obstacles=tuple(Obstacle(shape) for shape in raw.shapes),
        home=raw.home,
    )

"""The OMPL side of `rcm bench`: OMPL 2.0's planners on exactly our RCM problem.

Shared with our planners: the constraint (our codimension-2 residual rcm_residual and its Jacobian,
as an ompl.base.Constraint), state validity (our ValidityChecker.is_valid: every check of the
problem, answered by the compiled kernel as our planners' are: the reference's verdicts,
tests/test_kernel.py), start, goal and goal region (joint-space L2 ball of goal_tolerance), the
seeds. OMPL's own: sampling, steering on the manifold, motion validation and search. Every path
OMPL returns is measured afterwards by our metrics and certified edge check, exactly as ours are.

Importing this module fails with ImportError when the optional `ompl` package is missing (see
requirements/python.txt); the benchmark then skips the OMPL part.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from ..core import RobotData, ValidityChecker, path_metrics, rcm_residual, rcm_residual_jacobian
from ..core.metrics import path_length
from ..core.native import NativeChecker
from ..core.space import ConstrainedSpace

VERSION = metadata.version("ompl")

SPACES = {
    "PJ": "ProjectedStateSpace",
    "AT": "AtlasStateSpace",
    "TB": "TangentBundleStateSpace",
    "RV": "RealVectorStateSpace, rejecting",
}
OMPL_PLANNERS = ("RRTConnect", "RRT", "RRTstar", "InformedRRTstar")
OPTIMIZING = frozenset({"RRTstar", "InformedRRTstar"})
COUNTERPART = {
    "RRTConnect": "rrt_connect",
    "RRT": "rrt",
    "RRTstar": "rrt_star",
    "InformedRRTstar": "informed_rrt_star",
}
# Step sizes [rad]. RRTConnect: our rrt_connect's step. The RRT family on the real-vector space:
# the seed's step, with the seed's goal bias (the seed's rejecting approach, as our rrt / rrt_star
# run it). On the constrained spaces the seed's 0.01 rad cannot be used: OMPL's manifold traversal
# (ProjectedStateSpace::traverseManifold) accepts any motion shorter than its step delta (0.05 rad)
# without validity-checking it, so the range stays at 3 delta there.
CONNECT_RANGE = 0.15
SEED_RANGE = 0.01
SEED_GOAL_BIAS = 0.7


@dataclass(frozen=True)
class OmplConfig:
    space: str  # key of SPACES
    planner: str  # one of OMPL_PLANNERS

    @property
    def name(self) -> str:
        return f"ompl_{self.space}_{self.planner}"

    @property
    def label(self) -> str:
        return f"OMPL {self.space} {self.planner}"

    @property
    def counterpart(self) -> str:
        return COUNTERPART[self.planner]

    @property
    def optimizing(self) -> bool:
        return self.planner in OPTIMIZING

    @property
    def range(self) -> float:
        return SEED_RANGE if self.space == "RV" and self.planner != "RRTConnect" else CONNECT_RANGE

    @property
    def goal_bias(self) -> float | None:
        return None if self.planner == "RRTConnect" else SEED_GOAL_BIAS

    def parameters(self) -> dict:
        return {
            "space_key": self.space,
            "space": SPACES[self.space],
            "planner": self.planner,
            "range": self.range,
            "goal_bias": self.goal_bias,
            "optimizing": self.optimizing,
            "counterpart": self.counterpart,
        }


CONFIGS = tuple(OmplConfig(space, planner) for space in SPACES for planner in OMPL_PLANNERS)


class RcmManifold(ob.Constraint):
    """Our RCM residual as an OMPL constraint: ambient dimension 7, codimension 2 [m]."""

    def __init__(self, robot, point: np.ndarray, tolerance: float):
        super().__init__(robot.nq, 2, tolerance)
        self._data = RobotData(robot)
        self._point = point
        self.calls = 0

    def function(self, x, out):
        self.calls += 1
        out[:] = rcm_residual(self._data, x, self._point)

    def jacobian(self, x, out):
        out[:, :] = rcm_residual_jacobian(self._data, x, self._point)[1]


_log_handler = None


def log_to(path: Path) -> None:
    """Send OMPL's warnings and errors to a file (they would otherwise interleave with the
    tables)."""
    global _log_handler  # OMPL keeps a raw pointer: the handler must outlive every solve
    path.parent.mkdir(parents=True, exist_ok=True)
    path.unlink(missing_ok=True)  # OMPL appends
    _log_handler = ou.OutputHandlerFile(str(path))
    ou.useOutputHandler(_log_handler)
    ou.setLogLevel(ou.LOG_WARN)


def logged_messages(path: Path) -> list[str]:
    """The distinct messages of an OMPL log (numbered space names merged), for the report."""
    if not path.is_file():
        return []
    messages = (
        re.sub(r"Space\d+", "Space<n>", line.strip())
        for line in path.read_text().splitlines()
        if line.startswith(("Warning:", "Error:"))
    )
    return list(dict.fromkeys(messages))


def _seed(seed: int) -> None:
    # setSeed re-seeds OMPL's generator of per-object seeds, so each trial's objects (built after
    # this) draw the same numbers for the same seed. After the first trial OMPL logs that "random
    # number generation already started"; that warning does not apply to objects created
    # afterwards.
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed)
    ou.setLogLevel(level)


def on_manifold_tolerance(checker: ValidityChecker) -> float:
    """OMPL's projection tolerance [m]: the one our projecting planner converges to."""
    return ConstrainedSpace(checker, projection=True).projection_tolerance


def constraint_satisfied(checker: ValidityChecker, q: np.ndarray) -> bool:
    residual = rcm_residual(RobotData(checker.robot), q, checker.constraint.point)
    return float(np.linalg.norm(residual)) <= on_manifold_tolerance(checker)


def _states(path, nq: int) -> np.ndarray:
    return np.array(
        [[path.getState(k)[i] for i in range(nq)] for k in range(path.getStateCount())]
    )


def _spaces(checker: ValidityChecker, config: OmplConfig):
    """The state space, its space information and the RCM constraint (None: rejecting)."""
    robot = checker.robot
    ambient = ob.RealVectorStateSpace(robot.nq)
    bounds = ob.RealVectorBounds(robot.nq)
    for i in range(robot.nq):
        bounds.setLow(i, float(robot.lower[i]))
        bounds.setHigh(i, float(robot.upper[i]))
    ambient.setBounds(bounds)
    if config.space == "RV":
        return ambient, ob.SpaceInformation(ambient), None
    constraint = RcmManifold(robot, checker.constraint.point, on_manifold_tolerance(checker))
    space = getattr(ob, SPACES[config.space])(ambient, constraint)
    information = (
        ob.TangentBundleSpaceInformation
        if config.space == "TB"
        else ob.ConstrainedSpaceInformation
    )
    return space, information(space), constraint


def _setup(
    checker: ValidityChecker,
    kernel: NativeChecker,
    config: OmplConfig,
    start,
    goal,
    goal_tolerance: float,
):
    """An OMPL SimpleSetup of the problem, states checked by `kernel` (checker's checks);
    returns it, its planner, objective, space information, constraint (None: rejecting) and the
    validity-check counter."""
    nq = checker.robot.nq
    space, info, constraint = _spaces(checker, config)
    counter = {"validity_checks": 0}

    def is_valid(state) -> bool:
        counter["validity_checks"] += 1
        return kernel.is_valid(np.array([state[i] for i in range(nq)]))

    setup = og.SimpleSetup(info)
    setup.setStateValidityChecker(is_valid)
    ends = space.allocState(), space.allocState()
    for state, q in zip(ends, (start, goal)):
        if config.space == "RV":
            for i in range(nq):
                state[i] = float(q[i])
        else:
            state.copy([float(v) for v in q])
            if config.space in ("AT", "TB"):
                space.anchorChart(state)
    setup.setStartAndGoalStates(*ends, goal_tolerance)
    objective = ob.PathLengthOptimizationObjective(info)
    setup.setOptimizationObjective(objective)
    planner = getattr(og, config.planner)(info)
    planner.setRange(config.range)
    if config.goal_bias is not None:
        planner.setGoalBias(config.goal_bias)
    setup.setPlanner(planner)
    setup.setup()
    return setup, planner, objective, info, constraint, counter


def _solve(setup, objective, optimizing: bool, time_limit: float, budget: float):
    """Solve to the first solution; optimizing planners then improve it until `budget` s in all.
    Returns (status, time to the first solution, solve time)."""
    if optimizing:
        default_threshold = objective.getCostThreshold()
        objective.setCostThreshold(ob.Cost(math.inf))  # any solution satisfies: stop at the first
    status = setup.solve(time_limit)
    first = solve_time = setup.getLastPlanComputationTime()
    if optimizing and setup.haveExactSolutionPath() and budget > first:
        objective.setCostThreshold(default_threshold)
        status = setup.solve(budget - first)  # continues on the same tree
        solve_time += setup.getLastPlanComputationTime()
    return status, first, solve_time


def _path_figures(checker: NativeChecker, solution, goal, first: float, trial: dict) -> dict:
    """Our metrics of OMPL's solution, along the states its motion validation stepped through."""
    nq = checker.robot.nq
    raw = _states(solution, nq)
    solution.interpolate()
    dense = _states(solution, nq)
    metrics = path_metrics(
        RobotData(checker.robot),
        dense,
        goal,
        checker.constraint.point,
        planning_time=trial["search_time"],
        iterations=0,
        nodes=trial["nodes"],
        time_to_first_solution=first,
    )
    return {
        "time_to_first_solution": first,
        "raw_path_length": metrics.path_length,
        "raw_distance_to_goal": metrics.distance_to_goal,
        "raw_max_rcm_error": metrics.max_rcm_error,
        "raw_certified": all(checker.check_edge(a, b).ok for a, b in zip(dense[:-1], dense[1:])),
        "chord_path_length": path_length(raw),
        "waypoints": len(raw),
        "dense_waypoints": len(dense),
    }


def run_trial(
    checker: ValidityChecker,
    kernel: NativeChecker,
    config: OmplConfig,
    start: np.ndarray,
    goal: np.ndarray,
    goal_tolerance: float,
    seed: int,
    time_limit: float,
    budget: float,
) -> dict:
    """One OMPL solve. Non-optimizing planners stop at the first solution (or time_limit).
    Optimizing ones first run until their first solution (time_limit at most: time to first
    solution), then improve it until `budget` seconds of solve time are spent in all."""
    _seed(seed)
    setup, planner, objective, info, constraint, counter = _setup(
        checker, kernel, config, start, goal, goal_tolerance
    )
    status, first, solve_time = _solve(setup, objective, config.optimizing, time_limit, budget)
    success = bool(setup.haveExactSolutionPath())
    data = ob.PlannerData(info)
    planner.getPlannerData(data)
    trial = {
        "seed": seed,
        "success": success,
        "code": status.asString(),
        "search_time": solve_time,
        "nodes": int(data.numVertices()),
        "validity_checks": counter["validity_checks"],
        "constraint_calls": constraint.calls if constraint is not None else 0,
    }
    if success:
        trial.update(_path_figures(kernel, setup.getSolutionPath(), goal, first, trial))
    return trial


def run_trials(
    checker: ValidityChecker,
    config: OmplConfig,
    start,
    goal,
    goal_tolerance: float,
    seeds,
    time_limit: float,
    budget: float,
) -> list[dict]:
    trials, kernel = [], NativeChecker.from_checker(checker)
    for seed in seeds:
        try:
            trials.append(
                run_trial(
                    checker, kernel, config, start, goal, goal_tolerance, seed, time_limit, budget
                )
            )
        except Exception as error:  # an OMPL feature that fails: record its exact error, go on
            trials.append(
                {
                    "seed": seed,
                    "success": False,
                    "code": "EXCEPTION",
                    "error": f"{type(error).__name__}: {error}",
                }
            )
    return trials


def skip_reason(checker: ValidityChecker, config: OmplConfig, start, goal) -> str:
    """Why a configuration cannot solve this problem by construction ('' if it can)."""
    if config.space == "RV":
        return ""
    off = [
        name
        for name, q in (("start", start), ("goal", goal))
        if not constraint_satisfied(checker, q)
    ]
    if not off:
        return ""
    return (
        f"{' and '.join(off)} not on the RCM manifold (|residual| > "
        f"{on_manifold_tolerance(checker):g} m): "
        "OMPL's ConstrainedMotionValidator accepts a motion only when both its ends satisfy "
        "the constraint, "
        f"so no motion can connect the {' or the '.join(off)}"
    )

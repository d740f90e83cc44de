"""Running the trials of `rcm bench`: our planners through the whole request (RcmPlanner.plan),
OMPL's through its adapter (bench.ompl), and what the machine was."""

from __future__ import annotations

import contextlib
import os
import platform
import subprocess
import time
from dataclasses import dataclass, replace
from importlib import metadata
from pathlib import Path

import numpy as np

from ..core import (
    PlannerSettings,
    PlanRequest,
    RcmConstraint,
    RcmPlanner,
    RobotModel,
    ValidityChecker,
    native,
    path_metrics,
)
from .stats import summarise

try:
    from . import ompl as bench_ompl

    OMPL_MISSING = ""
except ImportError as error:  # optional dependency (requirements/python.txt)
    bench_ompl = None
    OMPL_MISSING = f"{type(error).__name__}: {error}"

SCENES = ("seed_report", "seed_strict", "seed_patient", "seed_patient_mesh")
OURS = ("rrt", "rrt_star", "informed_rrt_star", "rrt_connect")
OWN_PORT_PLANNER = "rrt_connect"  # the planner whose requests also carry their own port
OWN_PORT, NEW_PORT = f"{OWN_PORT_PLANNER} (own port)", f"{OWN_PORT_PLANNER} (new port)"


def environment() -> dict:
    """Machine, versions and load: what a re-run needs to be compared with this one."""
    versions = {}
    for package in ("numpy", "pin", "coal", "toppra", "mujoco", "matplotlib", "ompl"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    cpu = platform.processor()
    with contextlib.suppress(OSError, StopIteration):
        cpu = next(
            line.split(":", 1)[1].strip()
            for line in Path("/proc/cpuinfo").read_text().splitlines()
            if line.startswith("model name")
        )
    try:
        root = Path(__file__).resolve().parent
        commit = (
            subprocess.run(
                ["git", "describe", "--always", "--dirty"],
                cwd=root,
                capture_output=True,
                text=True,
                timeout=10,
            ).stdout.strip()
            or None
        )
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpu": cpu,
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "versions": versions,
        "commit": commit,
        "load_average": list(os.getloadavg()),
        "openblas": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")},
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def make_planner(problem: str, robot: RobotModel) -> RcmPlanner:
    # checks={}: the problem's own checks apply (planner_node.yaml turns every check on). No
    # execution margin: the same tolerance as OMPL's side of the comparison and the seed's
    # experiment.
    return RcmPlanner(
        replace(PlannerSettings.load(), problem=problem, checks={}, execution_margin=0.0), robot
    )


def problem_checker(planner: RcmPlanner) -> ValidityChecker:
    p = planner.problem
    return ValidityChecker(planner.robot, p.constraint, planner.checks, p.obstacles)


@dataclass(frozen=True)
class Case:
    """What a trial plans: from start to goal, with the port the request carries (None: the
    planner's default)."""

    start: np.ndarray
    goal: np.ndarray
    constraint: RcmConstraint | None = None


def default_case(planner: RcmPlanner, with_port: bool = False) -> Case:
    """The planner's problem; with_port: its port in the request."""
    problem = planner.problem
    return Case(problem.start, problem.goal, problem.constraint if with_port else None)


def our_trial(
    planner: RcmPlanner, name: str, seed: int, time_limit: float, case: Case | None = None
) -> dict:
    """One request of `case` (default: the planner's problem); the raw path is judged by the
    planner's checker of the request's port (its whole tolerance)."""
    case = case or default_case(planner)
    result = planner.plan(
        PlanRequest(
            planner=name,
            start=case.start,
            goal=case.goal,
            constraint=case.constraint,
            seed=seed,
            time_limit=time_limit,
        )
    )
    trial = {
        "seed": seed,
        "success": result.success,
        "code": result.code.name,
        "search_time": result.search_time,
    }
    if result.metrics is not None:  # of the final trajectory; planning_time = the whole request
        trial.update(result.metrics.as_dict())
    trial.update({f"phase_{phase}": seconds for phase, seconds in result.phases.items()})
    if result.search is not None and result.search.path is not None:
        checker = planner.checker(planner.request_constraint(case.constraint))
        if planner.settings.kernel == "native":  # the same verdicts (tests/test_kernel.py), fast
            checker = native.NativeChecker.from_checker(checker)
        trial.update(_raw_figures(planner, checker, result, case))
    elif not result.success:
        trial["error"] = result.message
    return trial


def _raw_figures(planner: RcmPlanner, checker, result, case: Case) -> dict:
    """The search path's figures (what the seed measured: it had no shortcutting)."""
    raw = result.search.path
    metrics = path_metrics(
        planner.robot.create_data(),
        raw,
        case.goal,
        checker.constraint.point,
        planning_time=result.search_time,
        iterations=result.search.iterations,
        nodes=result.search.nodes,
    )
    return {
        "raw_path_length": metrics.path_length,
        "raw_distance_to_goal": metrics.distance_to_goal,
        "raw_max_rcm_error": metrics.max_rcm_error,
        "raw_waypoints": len(raw),
        "raw_certified": all(checker.check_edge(a, b).ok for a, b in zip(raw[:-1], raw[1:])),
    }


def run_ours(planner: RcmPlanner, names, seeds, time_limit: float) -> dict[str, list[dict]]:
    planner.plan(
        PlanRequest(start=planner.problem.start, goal=planner.problem.goal, seed=1)
    )  # warm-up
    return {name: [our_trial(planner, name, seed, time_limit) for seed in seeds] for name in names}


def own_port_trials(
    planner: RcmPlanner, case: Case, seeds, time_limit: float
) -> dict[str, list[dict]]:
    """The user's path: OWN_PORT_PLANNER requests that carry their own port (`case.constraint`,
    as a new object) to `planner`.
    - own port: the planner has met the port before (one warm-up request); its checkers are
      kept by value, as for a client that sends its port with every request.
    - new port: never met: the port moved by `seed` micrometres along each axis, each request a
      new value (as a reachability map or a new patient), the planner's cache emptied first; its
      checkers are built within the request (the setup phase)."""
    port = case.constraint
    own = replace(case, constraint=replace(port))
    planner.plan(PlanRequest(start=case.start, goal=case.goal, constraint=own.constraint, seed=1))
    trials = {
        OWN_PORT: [our_trial(planner, OWN_PORT_PLANNER, seed, time_limit, own) for seed in seeds],
        NEW_PORT: [],
    }
    for seed in seeds:
        planner.ports.clear()
        new = replace(case, constraint=replace(port, point=port.point + seed * 1e-6))
        trials[NEW_PORT].append(our_trial(planner, OWN_PORT_PLANNER, seed, time_limit, new))
    return trials


def optimizing_budget(our_summary: dict | None, time_limit: float) -> float:
    """An optimizing OMPL planner gets the median search time its counterpart of ours needed
    (equal-time comparison of path quality), at most the time limit."""
    if our_summary is None or our_summary["search_time"] is None:
        return time_limit
    return min(time_limit, our_summary["search_time"]["median"])


def run_ompl(planner: RcmPlanner, our_summaries: dict, seeds, time_limit: float) -> dict:
    checker = problem_checker(planner)
    p = planner.problem
    results = {}
    for config in bench_ompl.CONFIGS:
        reason = bench_ompl.skip_reason(checker, config, p.start, p.goal)
        budget = (
            optimizing_budget(our_summaries.get(config.counterpart), time_limit)
            if config.optimizing
            else None
        )
        entry = {
            "label": config.label,
            "parameters": config.parameters(),
            "time_limit": time_limit,
            "budget": budget,
        }
        if reason:
            entry["skipped"] = reason
        else:
            started = time.perf_counter()
            entry["trials"] = bench_ompl.run_trials(
                checker,
                config,
                p.start,
                p.goal,
                p.goal_tolerance,
                seeds,
                time_limit,
                budget or time_limit,
            )
            entry["summary"] = summarise(entry["trials"])
            print(
                f"  {config.label}: {entry['summary']['success_rate']:.0%} solved "
                f"({time.perf_counter() - started:.1f} s)",
                flush=True,
            )
        results[config.name] = entry
    return results

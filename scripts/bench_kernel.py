"""Micro-benchmarks of the compiled kernel (rcm_kernel via core.native) beside the Python
reference, in the same run. Prints medians; not a test (nothing is asserted).

    source scripts/env.sh && python scripts/bench_kernel.py [--seeds 8] [--reference-seeds 3]

Configuration checks run over 10,000 distinct configurations near the RCM manifold (the reference
keeps a cache: distinct ones defeat it); the kernel's figure is per configuration of one batched
call (is_valid_many), its per-call figure includes the binding. Whole requests: search + shortcut +
densify + timing + the dense RCM error, with the node's settings (planner_node.yaml) and no
execution margin, as `rcm bench` plans.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from rcm_planner.bench import make_planner
from rcm_planner.core import PlanRequest, RobotModel, project_to_rcm
from rcm_planner.core import native
from rcm_planner.core.planners import PlanningTask

CONFIGURATIONS = 10_000
EDGE_LENGTH = 0.15  # rad


def per_item(function, items, repeats: int = 3) -> float:
    """Median over repeats of the time per item [s] of calling function on every item."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        for item in items:
            function(item)
        times.append((time.perf_counter() - started) / len(items))
    return statistics.median(times)


def near_manifold(kernel, problem, count: int, rng) -> np.ndarray:
    qs = []
    while len(qs) < count:
        projected = kernel.project(problem.start + rng.normal(scale=0.3, size=7))
        if projected.converged and kernel.is_valid(projected.q):
            qs.append(projected.q + rng.normal(scale=1e-4, size=7))
    return np.array(qs)


def manifold_edges(kernel, qs, rng) -> list[tuple[np.ndarray, np.ndarray]]:
    edges = []
    for q0 in qs:
        step = rng.normal(size=7)
        projected = kernel.project(q0 + EDGE_LENGTH * step / np.linalg.norm(step))
        if projected.converged:
            edges.append((q0, projected.q))
    return edges


def micro(planner, rng) -> list[tuple[str, float, float]]:
    problem = planner.problem
    checker = planner.checker()
    kernel = native.NativeChecker.from_checker(checker)
    qs = near_manifold(kernel, problem, CONFIGURATIONS, rng)
    batch = []
    for _ in range(5):
        started = time.perf_counter()
        kernel.is_valid_many(qs)
        batch.append((time.perf_counter() - started) / len(qs))
    scratch = checker._scratch()
    rows = [
        (
            "configuration check, batched (is_valid_many)",
            statistics.median(batch),
            per_item(checker.is_valid, qs[:2000], 1),
        ),
        (
            "configuration check, one call (NativeChecker.is_valid)",
            per_item(kernel.is_valid, qs),
            per_item(checker.is_valid, qs[2000:4000], 1),
        ),
        (
            "every exact value (measure)",
            per_item(kernel.measure, qs),
            per_item(lambda q: checker._evaluate(q, scratch), qs[4000:6000], 1),
        ),
    ]
    edges = manifold_edges(kernel, qs[:1000], rng)
    reference_edge = per_item(lambda e: checker.check_edge(*e), edges[:200], 1)
    rows.append((f"certified {EDGE_LENGTH} rad edge on the manifold (rcm_kernel.Checker)",
                 per_item(lambda e: kernel.native.check_edge(*e), edges), reference_edge))
    rows.append((f"certified {EDGE_LENGTH} rad edge, through NativeChecker.check_edge",
                 per_item(lambda e: kernel.check_edge(*e), edges), reference_edge))
    data = planner.robot.create_data()
    starts = qs[:1000] + rng.normal(scale=0.05, size=(1000, 7))
    rows.append(
        (
            "projection onto the RCM (5e-2 rad off)",
            per_item(kernel.project, starts),
            per_item(lambda q: project_to_rcm(data, q, problem.constraint.point), starts[:200], 1),
        )
    )
    return rows


def kernel_request(planner, kernel, name: str, seed: int) -> tuple[float, dict, int]:
    """The whole request in the kernel, as RcmPlanner._plan does it after validation."""
    problem, settings = planner.problem, planner.settings
    planner_settings = planner.planner_settings(name)
    started = time.perf_counter()
    task = PlanningTask(
        start=problem.start,
        goal=problem.goal,
        goal_tolerance=problem.goal_tolerance,
        max_iterations=int(planner_settings.get("max_iterations", 300)),
        time_limit=0.75 * settings.time_limit,
        step_size=float(planner_settings.get("max_step", 0.15)),
        seed=seed,
    )
    plan = native.plan_path(
        kernel,
        name,
        task,
        planner_settings,
        velocity_limit=planner.robot.velocity_limit * settings.velocity_scale,
        acceleration_limit=np.full(7, settings.acceleration_limit),
        period=settings.trajectory_period,
        shortcut_attempts=settings.shortcut_attempts,
        densify_gap=settings.densify_gap,
    )
    mark = time.perf_counter()
    native.max_rcm_error(kernel, plan.trajectory.positions, problem.constraint.point)
    phases = dict(plan.phases, metrics=time.perf_counter() - mark)
    return time.perf_counter() - started, phases, plan.search.iterations


def requests(planner, seeds, reference_seeds) -> list[tuple[str, float, float, dict]]:
    kernel = native.NativeChecker.from_checker(planner.checker())
    problem = planner.problem
    rows = []
    for name in ("rrt_connect", "rrt", "rrt_star", "informed_rrt_star"):
        runs = [kernel_request(planner, kernel, name, seed) for seed in seeds]
        phases = {key: statistics.median(run[1][key] for run in runs) for key in runs[0][1]}
        reference = [
            planner.plan(
                PlanRequest(planner=name, start=problem.start, goal=problem.goal, seed=seed)
            )
            for seed in reference_seeds
        ]
        rows.append(
            (
                name,
                statistics.median(run[0] for run in runs),
                statistics.median(r.metrics.planning_time for r in reference),
                phases,
            )
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=8)
    parser.add_argument("--reference-seeds", type=int, default=3)
    args = parser.parse_args()
    robot = RobotModel()
    rng = np.random.default_rng(0)
    for problem in ("seed_strict", "seed_patient"):
        planner = make_planner(problem, robot)
        start, goal = planner.problem.start, planner.problem.goal
        planner.plan(PlanRequest(start=start, goal=goal, seed=1))  # warm-up
        print(f"\n## {problem}\n\n{MICRO_HEADER}")
        for label, ours, reference in micro(planner, rng):
            print(f"| {label} | {ours * 1e6:.3g} | {reference * 1e6:.3g} | {reference / ours:.0f}x |")
        print(f"\n{REQUEST_HEADER}")
        seeds = range(1, args.seeds + 1), range(1, args.reference_seeds + 1)
        for name, ours, reference, phases in requests(planner, *seeds):
            split = " / ".join(f"{phases[key] * 1e3:.3g}" for key in PHASES)
            ratio = reference / ours
            print(f"| {name} | {ours * 1e3:.3g} | {reference * 1e3:.3g} | {ratio:.0f}x | {split} |")


MICRO_HEADER = "| micro-benchmark | kernel [us] | Python reference [us] | ratio |\n|---|---|---|---|"
PHASES = ("search", "shortcut", "densify", "timing", "metrics")
REQUEST_HEADER = ("| whole request | kernel [ms] | Python reference [ms] | ratio | kernel: "
                  f"{' / '.join(PHASES)} [ms] |\n|---|---|---|---|---|")


if __name__ == "__main__":
    main()

"""Benchmark of the planners on a problem over many seeds (offline: the core, no ROS).

    rcm bench [--problem seed_strict] [--trials 30] [--planners rrt rrt_connect ...] [--quick]

Prints, per planner: success rate, median / p90 planning time (whole pipeline, and the search alone,
which is what OMPL's solve() measures), path length, distance to goal, nodes, max RCM error; writes
the per-trial results and the machine/versions to out/bench/<problem>.json.
"""
from __future__ import annotations

import json
import platform
import time
from dataclasses import replace
from importlib import metadata
from pathlib import Path

import numpy as np

from .core import PLANNERS, PlannerSettings, PlanRequest, RcmPlanner

OUT = Path("out/bench")


def run_trials(planner: RcmPlanner, name: str, seeds) -> list[dict]:
    problem = planner.problem
    trials = []
    for seed in seeds:
        result = planner.plan(PlanRequest(planner=name, start=problem.start, goal=problem.goal, seed=seed))
        trial = {"seed": seed, "success": result.success, "code": result.code.name, "search_time": result.search_time}
        if result.metrics is not None:
            trial.update(result.metrics.as_dict())
        if result.search is not None:
            trial["nodes"], trial["iterations"] = result.search.nodes, result.search.iterations
        trials.append(trial)
    return trials


def summarise(trials: list[dict]) -> dict:
    solved = [t for t in trials if t["success"]]
    summary = {"trials": len(trials), "success_rate": len(solved) / len(trials)}
    for key in ("planning_time", "search_time", "path_length", "distance_to_goal", "nodes", "max_rcm_error"):
        values = np.array([t[key] for t in solved], dtype=float)
        summary[key] = {"median": float(np.median(values)), "p90": float(np.percentile(values, 90)),
                        "max": float(values.max())} if len(values) else None
    return summary


def environment() -> dict:
    versions = {}
    for package in ("numpy", "pin", "coal", "toppra", "mujoco"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return {"python": platform.python_version(), "machine": platform.machine(), "processor": platform.processor(),
            "cpus": __import__("os").cpu_count(), "platform": platform.platform(), "versions": versions,
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def table(summaries: dict) -> str:
    header = ("| planner | success | time median / p90 [ms] | search median [ms] | path [rad] | "
              "to goal [rad] | nodes | max RCM error [mm] |\n|---|---|---|---|---|---|---|---|")
    rows = []
    for name, s in summaries.items():
        if s["planning_time"] is None:
            rows.append(f"| {name} | {s['success_rate']:.0%} | - | - | - | - | - | - |")
            continue
        rows.append(f"| {name} | {s['success_rate']:.0%} | {s['planning_time']['median'] * 1e3:.1f} / "
                    f"{s['planning_time']['p90'] * 1e3:.1f} | {s['search_time']['median'] * 1e3:.1f} | "
                    f"{s['path_length']['median']:.3f} | {s['distance_to_goal']['median']:.2e} | "
                    f"{s['nodes']['median']:.0f} | {s['max_rcm_error']['max'] * 1e3:.4f} |")
    return "\n".join([header, *rows])


def main(args) -> int:
    settings = replace(PlannerSettings.load(), problem=args.problem)
    planner = RcmPlanner(settings)
    names = args.planners or sorted(PLANNERS)
    trials_count = 3 if args.quick else args.trials
    seeds = range(1, trials_count + 1)
    results, summaries = {}, {}
    planner.plan(PlanRequest(start=planner.problem.start, goal=planner.problem.goal, seed=1))   # warm-up
    for name in names:
        results[name] = run_trials(planner, name, seeds)
        summaries[name] = summarise(results[name])
        print(f"{name}: {summaries[name]['success_rate']:.0%} solved", flush=True)
    text = table(summaries)
    print(f"\n{args.problem}, {trials_count} trials (seeds 1..{trials_count}):\n{text}")
    OUT.mkdir(parents=True, exist_ok=True)
    report = {"problem": args.problem, "environment": environment(), "summaries": summaries, "trials": results}
    (OUT / f"{args.problem}.json").write_text(json.dumps(report, indent=1))
    (OUT / f"{args.problem}.md").write_text(text + "\n")
    print(f"\nwrote {OUT / (args.problem + '.json')} and .md")
    return 0 if all(s["success_rate"] > 0 for s in summaries.values()) else 1


def add_command(subparsers) -> None:
    bench = subparsers.add_parser("bench", help="benchmark the planners over many seeds (offline)")
    bench.add_argument("--problem", default="seed_strict")
    bench.add_argument("--trials", type=int, default=30)
    bench.add_argument("--planners", nargs="*", choices=sorted(PLANNERS))
    bench.add_argument("--quick", action="store_true", help="3 trials per planner")
    bench.set_defaults(handler=main)

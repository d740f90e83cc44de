"""Offline benchmark (the core, no ROS): the seed's experiment reproduced, side by side with OMPL.

    rcm bench [--problem seed_report seed_strict] [--trials 30] [--planners rrt ...] [--quick]
              [--time-limit 5] [--scaling-trials 10] [--no-ompl] [--no-scaling] [--out out/bench]

Per scene and planner, over seeds 1..N: success, search time (the search alone, comparable to OMPL's
solve time) and planning time (the whole pipeline), time to first solution, nodes, and for the raw
search path (what the seed measured: it had no shortcutting) and the final trajectory: path length,
distance to goal, max RCM error along the dense path. The same for OMPL's planners (bench_ompl.py)
when `ompl` is installed, measured by the same functions. Then a scaling study: search time vs RCM
tolerance and vs number of obstacles.

Writes to --out: bench.json (every trial, the settings, machine and versions), README_table.md (the
tables), box plots <scene>_<metric>.png and scaling.png (bench_plots.py), scenes/ (the scaling
problems), ompl.log (OMPL's warnings).
"""
from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import time
from dataclasses import replace
from importlib import metadata
from pathlib import Path

import numpy as np
import yaml
from iiwa_needle_description import Shape

from .core import (PLANNER_NAMES, CheckSettings, Obstacle, PlannerSettings, PlanRequest, RcmPlanner, RobotModel,
                   ValidityChecker, path_metrics, problem_path, project_to_rcm)

try:
    from . import bench_ompl
    OMPL_MISSING = ""
except ImportError as error:   # optional dependency (requirements/bench.txt)
    bench_ompl = None
    OMPL_MISSING = f"{type(error).__name__}: {error}"

SCENES = ("seed_report", "seed_strict")
OURS = ("rrt", "rrt_star", "informed_rrt_star", "rrt_connect")
TOLERANCES_MM = (20, 10, 5, 2, 1)
OBSTACLE_COUNTS = (0, 2, 4, 8)
SCALING_SCENE = "seed_strict"   # its start and goal lie on the RCM manifold, valid for every tolerance
SCALING_OURS = ("rrt_connect", "rrt")
SUMMARY_KEYS = ("search_time", "planning_time", "time_to_first_solution", "nodes", "raw_path_length",
                "raw_distance_to_goal", "raw_max_rcm_error", "path_length", "distance_to_goal", "max_rcm_error")
# The seed report's Fig. 7 to 10 claims, checked against our seed_report numbers.
SEED_RRT_TIME = 10.0          # s
SEED_STAR_DISTANCE = 0.001    # rad


def environment() -> dict:
    """Machine, versions and load: what a re-run needs to be compared with this one."""
    versions = {}
    for package in ("numpy", "pin", "coal", "toppra", "mujoco", "matplotlib", "ompl"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    cpu = platform.processor()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        root = Path(__file__).resolve().parent
        commit = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=root, capture_output=True,
                                text=True, timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {"python": platform.python_version(), "machine": platform.machine(), "cpu": cpu,
            "cpus": os.cpu_count(), "platform": platform.platform(), "versions": versions, "commit": commit,
            "load_average": list(os.getloadavg()),
            "openblas": {k: os.environ.get(k) for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")},
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


# -- our planners ---------------------------------------------------------------------------------
def make_planner(problem: str, robot: RobotModel) -> RcmPlanner:
    # checks={}: the problem's own checks apply (planner_node.yaml turns every check on).
    # No execution margin: the same tolerance as OMPL's side of the comparison and the seed's experiment.
    return RcmPlanner(replace(PlannerSettings.load(), problem=problem, checks={}, execution_margin=0.0), robot)


def problem_checker(planner: RcmPlanner) -> ValidityChecker:
    p = planner.problem
    return ValidityChecker(planner.robot, p.constraint, planner.checks, p.obstacles)


def our_trial(planner: RcmPlanner, checker: ValidityChecker, name: str, seed: int, time_limit: float) -> dict:
    problem = planner.problem
    result = planner.plan(PlanRequest(planner=name, start=problem.start, goal=problem.goal, seed=seed,
                                      time_limit=time_limit))
    trial = {"seed": seed, "success": result.success, "code": result.code.name, "search_time": result.search_time}
    if result.metrics is not None:
        trial.update(result.metrics.as_dict())   # of the final trajectory; planning_time = whole pipeline
    if result.search is not None and result.search.path is not None:
        raw = result.search.path
        metrics = path_metrics(planner.robot.create_data(), raw, problem.goal, problem.constraint.point,
                               planning_time=result.search_time, iterations=result.search.iterations,
                               nodes=result.search.nodes)
        trial.update(raw_path_length=metrics.path_length, raw_distance_to_goal=metrics.distance_to_goal,
                     raw_max_rcm_error=metrics.max_rcm_error, raw_waypoints=len(raw),
                     raw_certified=all(checker.check_edge(a, b).ok for a, b in zip(raw[:-1], raw[1:])))
    elif not result.success:
        trial["error"] = result.message
    return trial


def run_ours(planner: RcmPlanner, names, seeds, time_limit: float) -> dict[str, list[dict]]:
    checker = problem_checker(planner)
    planner.plan(PlanRequest(start=planner.problem.start, goal=planner.problem.goal, seed=1))   # warm-up
    return {name: [our_trial(planner, checker, name, seed, time_limit) for seed in seeds] for name in names}


# -- summaries ------------------------------------------------------------------------------------
def summarise(trials: list[dict]) -> dict:
    solved = [t for t in trials if t["success"]]
    summary = {"trials": len(trials), "success_rate": len(solved) / len(trials) if trials else 0.0}
    for key in SUMMARY_KEYS:
        values = np.array([t[key] for t in solved if t.get(key) is not None], dtype=float)
        values = values[np.isfinite(values)]
        summary[key] = {"median": float(np.median(values)), "p90": float(np.percentile(values, 90)),
                        "max": float(values.max()), "mean": float(values.mean())} if len(values) else None
    certified = [t["raw_certified"] for t in solved if "raw_certified" in t]
    summary["certified_rate"] = sum(certified) / len(certified) if certified else None
    errors = sorted({t["error"] for t in trials if t.get("error")})
    if errors:
        summary["errors"] = errors
    return summary


def _stat(summary: dict, key: str, which: str = "median", scale: float = 1.0, fmt: str = ".3g") -> str:
    value = summary.get(key)
    return "-" if value is None else format(value[which] * scale, fmt)


def planner_table(entries: dict[str, dict]) -> str:
    """entries: label -> summary."""
    rows = ["| planner | success | search [ms] | planning [ms] | first solution [ms] | nodes | raw path [rad] "
            "| raw to goal [rad] | raw max RCM [mm] | final path [rad] | final max RCM [mm] | certified |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for label, s in entries.items():
        certified = "-" if s["certified_rate"] is None else f"{s['certified_rate']:.0%}"
        rows.append(f"| {label} | {s['success_rate']:.0%} | {_stat(s, 'search_time', scale=1e3)} | "
                    f"{_stat(s, 'planning_time', scale=1e3)} | {_stat(s, 'time_to_first_solution', scale=1e3)} | "
                    f"{_stat(s, 'nodes', fmt='.0f')} | {_stat(s, 'raw_path_length', fmt='.4f')} | "
                    f"{_stat(s, 'raw_distance_to_goal', fmt='.2e')} | "
                    f"{_stat(s, 'raw_max_rcm_error', 'max', 1e3, '.3f')} | {_stat(s, 'path_length', fmt='.4f')} | "
                    f"{_stat(s, 'max_rcm_error', 'max', 1e3, '.3f')} | {certified} |")
    return "\n".join(rows)


def seed_claims(summaries: dict[str, dict]) -> list[str]:
    """The seed report's claims (Fig. 7 to 10) next to our seed_report numbers."""
    lines = []
    rrt = summaries.get("rrt")
    if rrt and rrt["planning_time"]:
        worst = rrt["planning_time"]["max"]
        lines.append(f"- RRT plans in under {SEED_RRT_TIME:g} s: {'yes' if worst < SEED_RRT_TIME else 'NO'} "
                     f"(slowest of {rrt['trials']}: {worst:.3f} s whole pipeline, success {rrt['success_rate']:.0%})")
    for name in ("rrt_star", "informed_rrt_star"):
        s = summaries.get(name)
        if s and s["raw_distance_to_goal"]:
            lines.append(f"- {name} ends about {SEED_STAR_DISTANCE:g} rad from the goal after 300 iterations: "
                         f"median {s['raw_distance_to_goal']['median']:.2g} rad, "
                         f"p90 {s['raw_distance_to_goal']['p90']:.2g} rad")
    lengths = {n: summaries[n]["raw_path_length"]["median"] for n in ("informed_rrt_star", "rrt_star", "rrt")
               if n in summaries and summaries[n]["raw_path_length"]}
    if len(lengths) == 3:
        holds = lengths["informed_rrt_star"] < lengths["rrt_star"] < lengths["rrt"]
        lines.append("- raw path length IRRT* < RRT* < RRT: " + ("yes" if holds else "NO") + " (medians: " +
                     ", ".join(f"{n} {v:.4f} rad" for n, v in lengths.items()) + ")")
    return lines


# -- OMPL -----------------------------------------------------------------------------------------
def optimizing_budget(our_summary: dict | None, time_limit: float) -> float:
    """An optimizing OMPL planner gets the median search time its counterpart of ours needed (equal-time
    comparison of path quality), at most the time limit."""
    if our_summary is None or our_summary["search_time"] is None:
        return time_limit
    return min(time_limit, our_summary["search_time"]["median"])


def run_ompl(planner: RcmPlanner, our_summaries: dict, seeds, time_limit: float) -> dict:
    checker = problem_checker(planner)
    p = planner.problem
    results = {}
    for config in bench_ompl.CONFIGS:
        reason = bench_ompl.skip_reason(checker, config, p.start, p.goal)
        budget = optimizing_budget(our_summaries.get(config.counterpart), time_limit) if config.optimizing else None
        entry = {"label": config.label, "parameters": config.parameters(), "time_limit": time_limit,
                 "budget": budget}
        if reason:
            entry["skipped"] = reason
        else:
            started = time.perf_counter()
            entry["trials"] = bench_ompl.run_trials(checker, config, p.start, p.goal, p.goal_tolerance, seeds,
                                                    time_limit, budget or time_limit)
            entry["summary"] = summarise(entry["trials"])
            print(f"  {config.label}: {entry['summary']['success_rate']:.0%} solved "
                  f"({time.perf_counter() - started:.1f} s)", flush=True)
        results[config.name] = entry
    return results


def _time_key(entry: dict) -> str:
    # Optimizing planners run for a set budget: their speed is their time to the first solution.
    return "time_to_first_solution" if entry["parameters"]["optimizing"] else "search_time"


def comparison_table(ours: dict[str, dict], ompl: dict) -> str:
    rows = ["| OMPL planner | vs ours | OMPL success | ours success | time measure | OMPL [ms] | ours [ms] "
            "| ours / OMPL | OMPL raw path [rad] | ours raw path [rad] | OMPL max RCM [mm] | OMPL certified "
            "| validity checks | constraint evals |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for entry in ompl.values():
        if "skipped" in entry:
            continue
        counterpart = entry["parameters"]["counterpart"]
        s, o = entry["summary"], ours.get(counterpart) or {}
        key = _time_key(entry)
        measure = "first solution" if key == "time_to_first_solution" else "search"
        ompl_time = s[key]["median"] if s[key] else None
        our_time = o[key]["median"] if o.get(key) else None
        ratio = f"{our_time / ompl_time:.3g}" if ompl_time and our_time else "-"
        certified = "-" if s["certified_rate"] is None else f"{s['certified_rate']:.0%}"
        checks = np.median([t["validity_checks"] for t in entry["trials"] if "validity_checks" in t] or [math.nan])
        evals = np.median([t["constraint_calls"] for t in entry["trials"] if "constraint_calls" in t] or [math.nan])
        rows.append(f"| {entry['label']} | {counterpart} | {s['success_rate']:.0%} | "
                    f"{format(o['success_rate'], '.0%') if o else '-'} | {measure} | {_stat(s, key, scale=1e3)} | "
                    f"{'-' if our_time is None else format(our_time * 1e3, '.3g')} | {ratio} | "
                    f"{_stat(s, 'raw_path_length', fmt='.4f')} | {_stat(o, 'raw_path_length', fmt='.4f')} | "
                    f"{_stat(s, 'raw_max_rcm_error', 'max', 1e3, '.3f')} | {certified} | {checks:.0f} | "
                    f"{evals:.0f} |")
    return "\n".join(rows)


def faster_slower(ours: dict[str, dict], ompl: dict) -> list[str]:
    """One line per compared pair: who is faster by how much (median times, as in the table)."""
    lines = []
    for entry in ompl.values():
        if "skipped" in entry:
            continue
        s, o = entry["summary"], ours.get(entry["parameters"]["counterpart"]) or {}
        key = _time_key(entry)
        if not (o.get(key) and s[key]):
            lines.append(f"- {entry['label']} vs {entry['parameters']['counterpart']}: no time to compare "
                         f"(success OMPL {s['success_rate']:.0%}, ours "
                         f"{format(o['success_rate'], '.0%') if o else 'not run'})")
            continue
        ratio = o[key]["median"] / s[key]["median"]
        verdict = f"ours {1 / ratio:.1f}x faster" if ratio < 1 else f"ours {ratio:.1f}x slower"
        lines.append(f"- {entry['label']} vs {entry['parameters']['counterpart']}: {verdict} "
                     f"({key.replace('_', ' ')})")
    return lines


def best_ompl(ompl: dict) -> list[str]:
    """The fastest (median search time) non-optimizing OMPL configurations that solved every trial:
    overall and on a constrained space, for the scaling study."""
    solved = {name: e["summary"]["search_time"]["median"] for name, e in ompl.items()
              if "summary" in e and e["summary"]["success_rate"] == 1.0 and e["summary"]["search_time"]
              and not e["parameters"]["optimizing"]}
    constrained = {n: t for n, t in solved.items() if ompl[n]["parameters"]["space_key"] != "RV"}
    return list(dict.fromkeys(min(group, key=group.get) for group in (solved, constrained) if group))


# -- scaling --------------------------------------------------------------------------------------
def reference_path(robot: RobotModel, problem) -> np.ndarray:
    """The straight joint-space line start -> goal pulled onto the RCM manifold: near the shortest path
    on it, and independent of any planner."""
    data = robot.create_data()
    line = [problem.start + s * (problem.goal - problem.start) for s in np.linspace(0.0, 1.0, 41)]
    return np.array([project_to_rcm(data, q, problem.constraint.point).q for q in line])


def place_spheres(robot: RobotModel, problem, count: int, seed: int = 0, clearance: float = 0.015) -> list[Obstacle]:
    """`count` spheres near the arm's links along the reference path but at least `clearance` from the
    arm at every configuration of it: the scene stays solvable, its edge checks get tight."""
    rng = np.random.default_rng(seed)
    path = reference_path(robot, problem)
    data = robot.create_data()
    links = [c for c in robot.capsules if not c.is_tool and c.joint >= 2]
    only_obstacles = CheckSettings(orientation=False, safety_radius=False, self_collision=False,
                                   joint_limits=False, obstacles=True)
    spheres = []
    while len(spheres) < count:
        q = path[rng.integers(len(path))]
        capsule = links[rng.integers(len(links))]
        data.update(q)
        pose = data.data.oMi[capsule.joint] * capsule.placement
        axis = pose.rotation[:, 2]
        on_axis = pose.translation + axis * capsule.half_length * rng.uniform(-1.0, 1.0)
        direction = rng.normal(size=3)
        direction -= axis * (direction @ axis)
        direction /= np.linalg.norm(direction)
        radius, gap = rng.uniform(0.03, 0.06), rng.uniform(0.02, 0.05)
        centre = on_axis + direction * (capsule.radius + radius + gap)
        sphere = Obstacle(Shape(f"sphere_{len(spheres)}", "sphere", center=centre, radius=radius))
        checker = ValidityChecker(robot, problem.constraint, only_obstacles, (sphere,))
        if min(checker.check(q).get("obstacles").value for q in path) >= clearance:
            spheres.append(sphere)
    return spheres


def write_scene(directory: Path, name: str, tolerance: float, spheres: list[Obstacle]) -> Path:
    """seed_strict with another RCM tolerance and obstacles, as a problem file RcmPlanner loads."""
    data = yaml.safe_load(problem_path(SCALING_SCENE).read_text())
    data["name"] = name
    data["rcm"]["tolerance"] = tolerance
    data["obstacles"] = [{"name": s.name, "type": "sphere", "center": [round(float(v), 6) for v in s.shape.center],
                          "radius": round(float(s.shape.radius), 6)} for s in spheres]
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.yaml"
    path.write_text(f"# Generated by `rcm bench` (scaling study): {SCALING_SCENE} with tolerance "
                    f"{tolerance * 1e3:g} mm and {len(spheres)} spheres.\n"
                    + yaml.safe_dump(data, sort_keys=False, default_flow_style=None))
    return path


def run_scaling(robot: RobotModel, out: Path, seeds, time_limit: float, ompl_names: list[str],
                tolerances_mm, obstacle_counts) -> dict:
    base = make_planner(SCALING_SCENE, robot).problem
    base_tolerance = base.constraint.tolerance
    spheres = place_spheres(robot, base, max(obstacle_counts))
    studies = {"tolerance_mm": [(t, t / 1e3, 0) for t in tolerances_mm],
               "obstacles": [(n, base_tolerance, n) for n in obstacle_counts]}
    configs = [c for c in bench_ompl.CONFIGS if c.name in ompl_names] if ompl_names else []
    results = {"seeds": list(seeds), "ompl": ompl_names, "base_tolerance_mm": base_tolerance * 1e3, "spheres": [
        {"center": s.shape.center.tolist(), "radius": s.shape.radius} for s in spheres]}
    for study, points in studies.items():
        rows = []
        for value, tolerance, n in points:
            scene = write_scene(out / "scenes", f"scaling_tol{tolerance * 1e3:g}mm_obst{n}", tolerance, spheres[:n])
            planner = make_planner(str(scene), robot)
            trials = run_ours(planner, SCALING_OURS, seeds, time_limit)
            p = planner.problem
            for config in configs:
                trials[config.name] = bench_ompl.run_trials(problem_checker(planner), config, p.start, p.goal,
                                                            p.goal_tolerance, seeds, time_limit, time_limit)
            row = {"value": value, "scene": str(scene),
                   "summaries": {name: summarise(t) for name, t in trials.items()}, "trials": trials}
            rows.append(row)
            print(f"  {study} = {value}: " + ", ".join(
                f"{name} {s['success_rate']:.0%} {_stat(s, 'search_time', scale=1e3)} ms"
                for name, s in row["summaries"].items()), flush=True)
        results[study] = rows
    return results


def scaling_table(scaling: dict) -> str:
    names = list(scaling["tolerance_mm"][0]["summaries"])
    blocks = []
    for study, title in (("tolerance_mm", "RCM tolerance [mm]"), ("obstacles", "spheres")):
        header = f"| {title} | " + " | ".join(f"{n} success | {n} search median / p90 [ms]" for n in names) + " |"
        rows = [header, "|---|" + "---|---|" * len(names)]
        for row in scaling[study]:
            cells = []
            for name in names:
                s = row["summaries"][name]
                cells += [f"{s['success_rate']:.0%}",
                          f"{_stat(s, 'search_time', scale=1e3)} / {_stat(s, 'search_time', 'p90', 1e3)}"]
            rows.append(f"| {row['value']} | " + " | ".join(cells) + " |")
        blocks.append("\n".join(rows))
    return "\n\n".join(blocks)


# -- report ---------------------------------------------------------------------------------------
WHY = """\
Why, as profiled when the benchmark was written (seed_strict on this 2-core machine; the lines above
give this run's ratios; e.g. `python -m cProfile -s tottime -m rcm_planner.cli bench --quick --no-scaling`):
- Both sides spend nearly all their time in the same Python code: our ValidityChecker.is_valid (~30 us:
  forward kinematics and coal distances of every capsule pair) and, on OMPL's constrained spaces, our
  residual (~4 us) and Jacobian (~44 us, ~32 us of it in two numpy.cross calls), which OMPL calls from C++
  through nanobind (~3.5 us a call). OMPL's C++ loop wins only where it makes fewer such calls: the
  "validity checks" and "constraint evals" columns count them per solve.
- rrt_connect, ours faster than OMPL's RRTConnect on every space: ours first tries the direct connection
  start -> goal by projected 0.15 rad steps, which on seed_strict arrives in one walk (8 nodes); OMPL's
  RRTConnect always grows towards random samples. On the projected space each sample is a uniform
  sample of the joint box projected by up to 50 Newton steps (often failing to converge), and every
  motion is re-projected every 0.05 rad (delta): ~10^4 constraint evaluations per solve; the atlas
  and tangent bundle spaces step on charts (~300). On seed_report ours is slower than OMPL's rejecting
  real-vector RRTConnect: the goal lies 8 mm off the manifold, where projected steps never arrive, so
  the direct connection fails and the trees must meet by sampling (~50 nodes); rejection joins start
  and goal inside the 20 mm tube with straight 0.15 rad steps (~10 nodes).
- rrt / rrt_star / informed_rrt_star, ours slower than OMPL's real-vector RRT family with the same
  parameters (0.01 rad steps, goal bias 0.7): on seed_strict our dense mode certifies every edge; the
  goal-biased line runs up to 9.98 mm from the port, within 0.1 mm of the 10 mm tolerance, so the
  certified radius is small and an edge costs ~8 state evaluations on average, where OMPL evaluates
  only a motion's end (its validity resolution, 1 % of the joint box extent ~ 0.14 rad, exceeds the
  step). On seed_report (nodes only: one evaluation per edge on both sides) the factor left, ~3, is
  our Python search loop against OMPL's C++ one. OMPL's RRT family on the atlas and tangent bundle
  spaces is faster than ours too because it steps 0.15 rad, not 0.01 rad (~12 nodes instead of ~160):
  a different parameter, not a faster implementation (on the projected space its sampling cost wins
  over that, see above).
- What OMPL's cheaper checks cost: "certified" is the share of solved trials whose whole path passes our
  certified edge check. Below 100 % (OMPL's real-vector paths on seed_strict), a path has an edge that
  either leaves a check between OMPL's samples or grazes a limit closer than can be certified (OMPL
  accepts waypoints with a margin of ~0). OMPL's ProjectedStateSpace does not validity-check a motion
  shorter than delta at all (ProjectedStateSpace::traverseManifold), which our ranges avoid.
"""


def readme_table(report: dict) -> str:
    env, settings = report["environment"], report["settings"]
    lines = [f"# Benchmark (`rcm bench`{' --quick' if settings['quick'] else ''})", "",
             f"{env['date']}, {env['cpu']} ({env['cpus']} CPUs), Python {env['python']}, "
             f"OMPL {settings['ompl']['version'] if 'ompl' in settings else 'not used'}, commit {env['commit']}; "
             f"{settings['trials']} trials per planner (seeds 1..{settings['trials']}), time limit "
             f"{settings['time_limit']:g} s. Load average at start {env['load_average'][0]:.2f}: "
             "other jobs on the machine make times noisy.", "",
             "Times are medians over solved trials; \"raw\" = the search path as the planner returned and "
             "validated it (ours: tree path; OMPL: solution path interpolated along its motions), \"final\" = our "
             "trajectory after shortcutting, densification and time parameterization. Max RCM error is the "
             "maximum over trials along the densely interpolated path (metrics.path_metrics).", ""]
    for scene in settings["scenes"]:
        data = report["scenes"][scene]
        entries = {name: s for name, s in data["ours"]["summaries"].items()}
        for name, entry in data.get("ompl", {}).items():
            if "summary" in entry:
                entries[entry["label"]] = entry["summary"]
        lines += [f"## {scene}", "", planner_table(entries), ""]
        if scene == "seed_report":
            lines += ["The seed report's claims (Fig. 7 to 10) against ours:", "",
                      *seed_claims(data["ours"]["summaries"]), ""]
        if "ompl" in data:
            skipped = {}
            for entry in data["ompl"].values():
                if "skipped" in entry:
                    skipped.setdefault(entry["skipped"], []).append(entry["label"].removeprefix("OMPL "))
            lines += [f"### {scene}: ours vs OMPL", "", comparison_table(data["ours"]["summaries"], data["ompl"]),
                      "", *faster_slower(data["ours"]["summaries"], data["ompl"]), ""]
            lines += [f"Not run on {scene} ({', '.join(labels)}): {reason}." for reason, labels in skipped.items()]
            lines += [""] if skipped else []
    if "ompl_skipped" in report:
        lines += [f"OMPL part skipped: {report['ompl_skipped']}", ""]
    if "scaling" in report:
        s = report["scaling"]
        lines += [f"## Scaling ({SCALING_SCENE}, {len(s['seeds'])} trials each)", "",
                  f"Search time vs RCM tolerance (no obstacles) and vs number of spheres (r = 3 to 6 cm, "
                  f"placed 2 to 5 cm from the arm's links along the straight manifold path start -> goal, "
                  f"at least 1.5 cm from the arm everywhere on it; tolerance {s['base_tolerance_mm']:g} mm). "
                  f"OMPL: the fastest configurations of {SCALING_SCENE} that solved every trial "
                  f"(overall and on a constrained space): {', '.join(s['ompl']) or 'not run'}.", "",
                  scaling_table(s), ""]
    if "ompl" in settings:
        o = settings["ompl"]
        lines += ["## OMPL settings", "",
                  f"OMPL {o['version']}: constraint = our rcm_residual / rcm_residual_jacobian (ambient 7, "
                  f"codimension 2), projection tolerance {o['projection_tolerance']:g} m (what our projecting "
                  f"planner converges to), validity = our ValidityChecker.is_valid (the problem's RCM tolerance "
                  f"and checks), same start, goal and goal tolerance; time limit {settings['time_limit']:g} s "
                  f"per trial. Ranges: RRTConnect {o['connect_range']} rad (our rrt_connect's step); RRT family "
                  f"{o['seed_range']} rad with goal bias {o['goal_bias']} on the real-vector space (the seed's, as "
                  f"our seed planners), {o['connect_range']} rad with goal bias {o['goal_bias']} on the constrained "
                  f"spaces (a motion shorter than OMPL's delta 0.05 rad is not validity-checked there). "
                  f"RRTstar / InformedRRTstar stop at their first solution (cost threshold infinite: "
                  f"time to first solution), then go on improving it until the median search time of our "
                  f"counterpart on that scene is spent: path quality at equal time (such time-limited runs "
                  f"do not repeat exactly; the others repeat seed by seed unless they hit the time limit).", ""]
        if report.get("ompl_warnings"):
            lines += ["OMPL's warnings (ompl.log, each once):", "", *[f"- `{w}`" for w in report["ompl_warnings"]], ""]
        lines.append(WHY)
    return "\n".join(lines)


def main(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    quick = args.quick
    trials = 3 if quick else args.trials
    seeds = list(range(1, trials + 1))
    time_limit = 1.0 if quick else args.time_limit
    scenes = args.problem
    names = args.planners or list(OURS)
    use_ompl = not args.no_ompl and bench_ompl is not None
    started = time.perf_counter()
    report = {"environment": environment(),
              "settings": {"scenes": scenes, "planners": names, "trials": trials, "quick": quick,
                           "time_limit": time_limit},
              "scenes": {}}
    if not use_ompl:
        report["ompl_skipped"] = "--no-ompl" if args.no_ompl else (
            f"cannot import ompl ({OMPL_MISSING}); install it with pip install -r requirements/bench.txt")
        print(f"OMPL part skipped: {report['ompl_skipped']}", flush=True)
    else:
        bench_ompl.log_to(out / "ompl.log")
        report["settings"]["ompl"] = {"version": bench_ompl.VERSION, "connect_range": bench_ompl.CONNECT_RANGE,
                                      "seed_range": bench_ompl.SEED_RANGE, "goal_bias": bench_ompl.SEED_GOAL_BIAS,
                                      "configs": {c.name: c.parameters() for c in bench_ompl.CONFIGS}}
    robot = RobotModel()
    for scene in scenes:
        planner = make_planner(scene, robot)
        print(f"{scene}: ours, {trials} trials", flush=True)
        ours = run_ours(planner, names, seeds, time_limit)
        summaries = {name: summarise(t) for name, t in ours.items()}
        for name, s in summaries.items():
            print(f"  {name}: {s['success_rate']:.0%} solved, search {_stat(s, 'search_time', scale=1e3)} ms",
                  flush=True)
        data = {"ours": {"trials": ours, "summaries": summaries}}
        if use_ompl:
            report["settings"]["ompl"]["projection_tolerance"] = bench_ompl.on_manifold_tolerance(
                problem_checker(planner))
            print(f"{scene}: OMPL {bench_ompl.VERSION}", flush=True)
            data["ompl"] = run_ompl(planner, summaries, seeds, time_limit)
        report["scenes"][scene] = data
    if not args.no_scaling:
        ompl_names = []
        if use_ompl and SCALING_SCENE in report["scenes"]:
            ompl_names = best_ompl(report["scenes"][SCALING_SCENE]["ompl"])
        print(f"scaling on {SCALING_SCENE}" + (f" (OMPL: {', '.join(ompl_names)})" if ompl_names else ""), flush=True)
        scaling_seeds = seeds[:1] if quick else seeds[:args.scaling_trials]
        tolerances, counts = ((10, 1), (0, 8)) if quick else (TOLERANCES_MM, OBSTACLE_COUNTS)
        report["scaling"] = run_scaling(robot, out, scaling_seeds, time_limit, ompl_names, tolerances, counts)
    if use_ompl:
        report["ompl_warnings"] = bench_ompl.logged_messages(out / "ompl.log")
    report["elapsed"] = time.perf_counter() - started
    (out / "bench.json").write_text(json.dumps(report, indent=1, default=float))
    text = readme_table(report)
    (out / "README_table.md").write_text(text)
    from . import bench_plots   # matplotlib only when the run got this far
    figures = bench_plots.plot_all(report, out)
    print(f"\n{text}\nwrote {out / 'bench.json'}, {out / 'README_table.md'} and {len(figures)} figures "
          f"in {report['elapsed']:.0f} s")
    solved_all = all(s["success_rate"] > 0 for d in report["scenes"].values() for s in d["ours"]["summaries"].values())
    return 0 if solved_all else 1


def add_command(subparsers) -> None:
    bench = subparsers.add_parser("bench", help="reproduce the seed's experiment, side by side with OMPL (offline)")
    bench.add_argument("--problem", nargs="+", default=list(SCENES), help="scenes (problem names or YAML files)")
    bench.add_argument("--trials", type=int, default=30, help="trials per planner, seeds 1..N")
    bench.add_argument("--planners", nargs="*", choices=PLANNER_NAMES, help="ours (default: all)")
    bench.add_argument("--time-limit", type=float, default=5.0, help="s per trial, ours and OMPL's")
    bench.add_argument("--scaling-trials", type=int, default=10, help="trials per point of the scaling study")
    bench.add_argument("--no-ompl", action="store_true", help="skip the OMPL side")
    bench.add_argument("--no-scaling", action="store_true", help="skip the scaling study")
    bench.add_argument("--out", default="out/bench", help="output directory")
    bench.add_argument("--quick", action="store_true", help="3 trials, 1 s OMPL limit, 4 scaling points, 1 trial each")
    bench.set_defaults(handler=main)

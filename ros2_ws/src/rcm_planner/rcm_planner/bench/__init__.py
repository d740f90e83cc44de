"""Offline benchmark (the core, no ROS): the seed's experiment reproduced, side by side with OMPL.

    rcm bench [--problem seed_report seed_strict] [--trials 30] [--planners rrt ...] [--quick]
              [--time-limit 5] [--scaling-trials 10] [--no-ompl] [--no-scaling] [--out out/bench]

Per scene and planner, over seeds 1..N: success, search time (the search alone, comparable to
OMPL's solve time) and planning time (the whole request), time to first solution, nodes, and for
the raw search path (what the seed measured: it had no shortcutting) and the final trajectory: path
length, distance to goal, max RCM error along the dense path. The same for OMPL's planners
(bench.ompl) when `ompl` is installed, measured by the same functions. Then a scaling study: search
time vs RCM tolerance and vs number of obstacles.

Writes to --out: bench.json (every trial, the settings, machine and versions), README_table.md (the
tables and the comparisons, generated from the numbers: bench.report), box plots
<scene>_<metric>.png and scaling.png (bench.plots), scenes/ (the scaling problems), ompl.log
(OMPL's warnings). Modules: runner (trials), stats (summaries), scenes (scaling scenes), report,
ompl, plots.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from ..core import PLANNER_NAMES, RobotModel
from .hard import hard_scenes, run_hard
from .micro import micro_benchmarks
from .readme import without_trials
from .report import readme_table
from .runner import (
    OMPL_MISSING,
    OURS,
    OWN_PORT_PLANNER,
    SCENES,
    bench_ompl,
    default_case,
    environment,
    make_planner,
    own_port_trials,
    problem_checker,
    run_ompl,
    run_ours,
)
from .scene_change import scene_changes
from .scenes import OBSTACLE_COUNTS, SCALING_SCENE, TOLERANCES_MM, run_scaling
from .stats import best_ompl, stat, summarise

MICRO_SCENES = ("seed_strict", "seed_patient", "seed_patient_mesh")
HARD_TRIALS = 3
HARD_TIME_LIMIT = (
    1.0  # s per trial: the seed planners often cannot hit a 2-10 mm shell by rejection
)


def _ompl_settings(report: dict, out: Path, no_ompl: bool) -> bool:
    """Whether OMPL runs; records why not, or its settings."""
    if no_ompl or bench_ompl is None:
        report["ompl_skipped"] = (
            "--no-ompl"
            if no_ompl
            else (
                f"cannot import ompl ({OMPL_MISSING}); run `make setup` (requirements/python.txt "
                "pins it)"
            )
        )
        print(f"OMPL part skipped: {report['ompl_skipped']}", flush=True)
        return False
    bench_ompl.log_to(out / "ompl.log")
    report["settings"]["ompl"] = {
        "version": bench_ompl.VERSION,
        "connect_range": bench_ompl.CONNECT_RANGE,
        "seed_range": bench_ompl.SEED_RANGE,
        "goal_bias": bench_ompl.SEED_GOAL_BIAS,
        "configs": {c.name: c.parameters() for c in bench_ompl.CONFIGS},
    }
    return True


def _scene(
    report: dict, robot: RobotModel, scene: str, names, seeds, time_limit: float, use_ompl: bool
) -> dict:
    planner = make_planner(scene, robot)
    print(f"{scene}: ours, {len(seeds)} trials", flush=True)
    ours = run_ours(planner, names, seeds, time_limit)
    if OWN_PORT_PLANNER in names:
        ours.update(own_port_trials(planner, default_case(planner, True), seeds, time_limit))
    summaries = {name: summarise(t) for name, t in ours.items()}
    for name, s in summaries.items():
        print(
            f"  {name}: {s['success_rate']:.0%} solved, search "
            f"{stat(s, 'search_time', scale=1e3)} ms",
            flush=True,
        )
    data = {"ours": {"trials": ours, "summaries": summaries}}
    if use_ompl:
        report["settings"]["ompl"]["projection_tolerance"] = bench_ompl.on_manifold_tolerance(
            problem_checker(planner)
        )
        print(f"{scene}: OMPL {bench_ompl.VERSION}", flush=True)
        data["ompl"] = run_ompl(planner, summaries, seeds, time_limit)
    return data


def _scaling(
    report: dict, robot: RobotModel, out: Path, args, seeds, time_limit: float, use_ompl: bool
) -> dict:
    ompl_names = []
    if use_ompl and SCALING_SCENE in report["scenes"]:
        ompl_names = best_ompl(report["scenes"][SCALING_SCENE]["ompl"])
    print(
        f"scaling on {SCALING_SCENE}"
        + (f" (OMPL: {', '.join(ompl_names)})" if ompl_names else ""),
        flush=True,
    )
    scaling_seeds = seeds[:1] if args.quick else seeds[: args.scaling_trials]
    tolerances, counts = ((10, 1), (0, 8)) if args.quick else (TOLERANCES_MM, OBSTACLE_COUNTS)
    return run_scaling(robot, out, scaling_seeds, time_limit, ompl_names, tolerances, counts)


def _kernel_parts(
    report: dict, robot: RobotModel, out: Path, args, time_limit: float, use_ompl: bool
) -> None:
    """The micro-benchmarks and the harder scenes (quick: fewer of both)."""
    if not args.no_micro:
        print("micro-benchmarks", flush=True)
        count = 2000 if args.quick else 10_000
        report["micro"] = {
            scene: micro_benchmarks(make_planner(scene, robot), count) for scene in MICRO_SCENES
        }
        print("scene changes", flush=True)
        planners = (make_planner(scene, robot) for scene in ("seed_patient", "seed_patient_mesh"))
        report["scene_changes"] = scene_changes(*planners, 5 if args.quick else 21)
    if args.hard_scenes:
        count = min(args.hard_scenes, 4) if args.quick else args.hard_scenes
        seeds = [1] if args.quick else list(range(1, HARD_TRIALS + 1))
        print(f"{count} harder scenes, {len(seeds)} trials each", flush=True)
        scenes = hard_scenes(robot, out / "scenes", count)
        report["hard"] = run_hard(robot, scenes, seeds, min(time_limit, HARD_TIME_LIMIT), use_ompl)


def main(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    trials = 3 if args.quick else args.trials
    seeds = list(range(1, trials + 1))
    time_limit = 1.0 if args.quick else args.time_limit
    names = args.planners or list(OURS)
    started = time.perf_counter()
    report = {
        "environment": environment(),
        "scenes": {},
        "settings": {
            "scenes": args.problem,
            "planners": names,
            "trials": trials,
            "quick": args.quick,
            "time_limit": time_limit,
        },
    }
    use_ompl = _ompl_settings(report, out, args.no_ompl)
    robot = RobotModel()
    for scene in args.problem:
        report["scenes"][scene] = _scene(report, robot, scene, names, seeds, time_limit, use_ompl)
    if not args.no_scaling:
        report["scaling"] = _scaling(report, robot, out, args, seeds, time_limit, use_ompl)
    _kernel_parts(report, robot, out, args, time_limit, use_ompl)
    if use_ompl:
        report["ompl_warnings"] = bench_ompl.logged_messages(out / "ompl.log")
    report["elapsed"] = time.perf_counter() - started
    (out / "bench.json").write_text(json.dumps(report, indent=1, default=float))
    summary = json.dumps(without_trials(report), separators=(",", ":"), default=float)
    (out / "bench_summary.json").write_text(summary)  # the README's numbers: bench.readme
    text = readme_table(report)
    (out / "README_table.md").write_text(text)
    from . import plots  # matplotlib only when the run got this far

    figures = plots.plot_all(report, out)
    print(
        f"\n{text}\nwrote {out / 'bench.json'}, {out / 'README_table.md'} and {len(figures)} "
        "figures "
        f"in {report['elapsed']:.0f} s"
    )
    solved_all = all(
        s["success_rate"] > 0
        for d in report["scenes"].values()
        for s in d["ours"]["summaries"].values()
    )
    return 0 if solved_all else 1


def add_command(subparsers) -> None:
    bench = subparsers.add_parser(
        "bench", help="reproduce the seed's experiment, side by side with OMPL (offline)"
    )
    bench.add_argument(
        "--problem", nargs="+", default=list(SCENES), help="scenes (problem names or YAML files)"
    )
    bench.add_argument("--trials", type=int, default=30, help="trials per planner, seeds 1..N")
    bench.add_argument("--planners", nargs="*", choices=PLANNER_NAMES, help="ours (default: all)")
    bench.add_argument(
        "--time-limit", type=float, default=5.0, help="s per trial, ours and OMPL's"
    )
    bench.add_argument(
        "--scaling-trials", type=int, default=10, help="trials per point of the scaling study"
    )
    bench.add_argument("--no-ompl", action="store_true", help="skip the OMPL side")
    bench.add_argument("--no-scaling", action="store_true", help="skip the scaling study")
    bench.add_argument(
        "--hard-scenes", type=int, default=20, help="generated harder scenes (0: none)"
    )
    bench.add_argument("--no-micro", action="store_true", help="skip the micro-benchmarks")
    bench.add_argument("--out", default="out/bench", help="output directory")
    bench.add_argument(
        "--quick",
        action="store_true",
        help="3 trials, 1 s limit, 4 scaling points and 4 harder scenes of 1 trial each",
    )
    bench.set_defaults(handler=main)

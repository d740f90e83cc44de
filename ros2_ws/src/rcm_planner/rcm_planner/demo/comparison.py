"""The demo's planner comparison: every planner plans the seed problem for several seeds (planned,
not executed), and the report gives their medians, with sentences generated from those numbers:
how the planners' search paths compare, what the star planners' improvement after their first
solution gained, and how close all of them come to the shortest path there can be.

Paths are compared by their cost, as the star planners count it: the path's joint-space length
plus the rest of the way to the goal (a path may end anywhere within the goal tolerance). No
path costs less than the straight segment from the start to the goal."""

from __future__ import annotations

from statistics import median

import numpy as np

COMPARISON_SEEDS = tuple(range(1, 8))
FIGURES = (
    "planning_time",
    "iterations",
    "first_solution_iteration",
    "nodes",
    "first_solution_cost",
    "search_cost",
    "returned_cost",
    "gain",  # the first solution's cost less the search path's: what improving gained
)
STARS = ("rrt_star", "informed_rrt_star")


def plan_seeds(client, problem, planner: str, seeds=COMPARISON_SEEDS) -> dict:
    """`planner`'s medians over `seeds` on the seed problem (PlanPath, not executed); raises
    RuntimeError naming the seed of a failed plan."""
    plans = []
    for seed in seeds:
        response = client.plan(start=problem.start, goal=problem.goal, planner=planner, seed=seed)
        if not response.success:
            raise RuntimeError(f"{planner} (seed {seed}): {response.message}")
        plans.append(_figures(response.metrics))
    return {
        "planner": planner,
        "seeds": list(seeds),
        **{key: float(median(plan[key] for plan in plans)) for key in FIGURES},
    }


def _figures(metrics) -> dict:
    """A plan's figures of FIGURES (from its PlanningMetrics)."""
    search_cost = metrics.search_path_length + metrics.distance_to_goal
    return {
        **{key: getattr(metrics, key) for key in FIGURES[:5]},
        "search_cost": search_cost,
        "returned_cost": metrics.path_length + metrics.distance_to_goal,
        # Never negative but for rounding: the first solution stays in the tree.
        "gain": max(0.0, metrics.first_solution_cost - search_cost),
    }


def comparison_table(rows: list[dict]) -> str:
    lines = [
        f"Medians over seeds {_seeds(rows)}, planned (not executed); costs are path length plus "
        "the rest of the way to the goal:",
        "",
        "| planner | planning time [ms] | samples drawn | first solution at sample | nodes | "
        "first solution cost [rad] | search path cost [rad] | returned path cost [rad] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['planner']} | {r['planning_time'] * 1e3:.1f} | {r['iterations']:.0f} | "
            f"{r['first_solution_iteration']:.0f} | {r['nodes']:.0f} | "
            f"{r['first_solution_cost']:.4f} | {r['search_cost']:.4f} | "
            f"{r['returned_cost']:.4f} |"
        )
    return "\n".join(lines)


def _seeds(rows: list[dict]) -> str:
    seeds = rows[0]["seeds"] if rows else []
    return f"{seeds[0]}-{seeds[-1]}" if seeds else "none"


def shortest_possible(problem) -> float:
    """A lower bound on any path's cost [rad]: the straight joint-space segment from the start
    to the goal (triangle inequality)."""
    return float(np.linalg.norm(problem.goal - problem.start))


def _percent(value: float, reference: float) -> str:
    return f"{abs(value / reference - 1) * 100:.1f}%"


def star_settings(settings) -> dict:
    """What the sentences say of the star planners' settings (rrt_star's: both have the same)."""
    star = settings.planners["rrt_star"]
    return {"improvement_iterations": star.improvement_iterations, "goal_bias": star.goal_bias}


def comparison_sentences(rows: list[dict], bound: float, star: dict) -> str:
    """What the medians say (bound: shortest_possible; star: star_settings)."""
    by_name = {r["planner"]: r for r in rows}
    if "rrt" not in by_name or not all(name in by_name for name in STARS):
        return ""
    rrt, stars = by_name["rrt"], [by_name[name] for name in STARS]
    costs = [s["search_cost"] for s in stars]
    shorter = all(cost < rrt["search_cost"] for cost in costs)
    firsts, gains = [s["first_solution_cost"] for s in stars], [s["gain"] for s in stars]
    returned = [r["returned_cost"] for r in rows]
    return " ".join(
        [
            f"RRT* and Informed RRT* {'find' if shorter else 'do NOT find'} shorter paths than "
            f"RRT: {costs[0]:.4f} and {costs[1]:.4f} rad against {rrt['search_cost']:.4f} rad "
            f"({_percent(costs[0], rrt['search_cost'])} and "
            f"{_percent(costs[1], rrt['search_cost'])} less), by choosing each new node's "
            "parent and rewiring its neighbours as the tree grows.",
            f"In the {star['improvement_iterations']} iterations after their first solution "
            f"they gained {gains[0]:.4f} and {gains[1]:.4f} rad: their first solutions were "
            f"within {_percent(firsts[0], bound)} and {_percent(firsts[1], bound)} of the least "
            f"any path can cost ({bound:.4f} rad, the straight joint-space segment from start to "
            f"goal), and the seed's goal bias sends {star['goal_bias']:.0%} of their samples to "
            "the goal, where the tree already is.",
            f"Shortcutting then brings every planner's returned path to "
            f"{min(returned):.4f}-{max(returned):.4f} rad, within "
            f"{_percent(max(returned), bound)} of that bound.",
        ]
    )

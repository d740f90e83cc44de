"""Statistics of `rcm bench` trials: medians and spreads over the solved trials."""

from __future__ import annotations

import numpy as np

PHASE_KEYS = (
    "phase_setup",
    "phase_search",
    "phase_shortcut",
    "phase_densify",
    "phase_timing",
    "phase_metrics",
)
SUMMARY_KEYS = PHASE_KEYS + (
    "search_time",
    "planning_time",
    "time_to_first_solution",
    "nodes",
    "raw_path_length",
    "raw_distance_to_goal",
    "raw_max_rcm_error",
    "path_length",
    "distance_to_goal",
    "max_rcm_error",
)


def summarise(trials: list[dict]) -> dict:
    solved = [t for t in trials if t["success"]]
    summary = {"trials": len(trials), "success_rate": len(solved) / len(trials) if trials else 0.0}
    for key in SUMMARY_KEYS:
        values = np.array([t[key] for t in solved if t.get(key) is not None], dtype=float)
        values = values[np.isfinite(values)]
        summary[key] = (
            {
                "median": float(np.median(values)),
                "p90": float(np.percentile(values, 90)),
                "max": float(values.max()),
                "mean": float(values.mean()),
            }
            if len(values)
            else None
        )
    certified = [t["raw_certified"] for t in solved if "raw_certified" in t]
    summary["certified_rate"] = sum(certified) / len(certified) if certified else None
    errors = sorted({t["error"] for t in trials if t.get("error")})
    if errors:
        summary["errors"] = errors
    return summary


def stat(
    summary: dict, key: str, which: str = "median", scale: float = 1.0, fmt: str = ".3g"
) -> str:
    value = summary.get(key)
    return "-" if value is None else format(value[which] * scale, fmt)


def time_key(entry: dict) -> str:
    # Optimizing planners run for a set budget: their speed is their time to the first solution.
    return "time_to_first_solution" if entry["parameters"]["optimizing"] else "search_time"


def best_ompl(ompl: dict) -> list[str]:
    """The fastest (median search time) non-optimizing OMPL configurations that solved every trial:
    overall and on a constrained space, for the scaling study."""
    solved = {
        name: e["summary"]["search_time"]["median"]
        for name, e in ompl.items()
        if "summary" in e
        and e["summary"]["success_rate"] == 1.0
        and e["summary"]["search_time"]
        and not e["parameters"]["optimizing"]
    }
    constrained = {n: t for n, t in solved.items() if ompl[n]["parameters"]["space_key"] != "RV"}
    return list(
        dict.fromkeys(min(group, key=group.get) for group in (solved, constrained) if group)
    )

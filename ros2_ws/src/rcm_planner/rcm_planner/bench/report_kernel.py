"""The parts of `rcm bench`'s report that measure the compiled kernel: micro-benchmarks, where the
whole request's time goes, and the harder scenes against OMPL; every comparing sentence generated
from the numbers."""

from __future__ import annotations

import numpy as np

from .hard import OMPL_PEER
from .runner import NEW_PORT, OWN_PORT
from .stats import PHASE_KEYS, stat


def micro_table(micro: dict) -> list[str]:
    """Per scene: the hot calls in the kernel and in the Python reference."""
    lines = [
        "## Micro-benchmarks (medians per call)",
        "",
        "| scene | call | kernel [us] | Python reference [us] | reference / kernel |",
        "|---|---|---|---|---|",
    ]
    for scene, calls in micro.items():
        for call, times in calls.items():
            lines.append(
                f"| {scene} | {call} | {times['kernel'] * 1e6:.3g} | "
                f"{times['reference'] * 1e6:.3g} | "
                f"{times['reference'] / times['kernel']:.0f}x |"
            )
    return [*lines, ""]


def phase_rows(scenes: dict, names=None) -> list[str]:
    """The table of where a whole request's time goes (medians over solved trials): every
    planner of every scene, or those of `names` each scene has."""
    lines = [
        "| scene | planner | whole request | setup | search | shortcut | densify | timing | "
        "metrics |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for scene, data in scenes.items():
        summaries = data["ours"]["summaries"]
        for name in summaries if names is None else [n for n in names if n in summaries]:
            cells = [
                stat(summaries[name], key, scale=1e3) for key in ("planning_time", *PHASE_KEYS)
            ]
            lines.append(f"| {scene} | {name} | " + " | ".join(cells) + " |")
    return lines


def phase_table(scenes: dict) -> list[str]:
    """Where a whole request's time goes, per scene and planner, and what an own port costs."""
    heading = "## Where the whole request goes (medians, ms)"
    return [heading, "", *phase_rows(scenes), "", *own_port_sentences(scenes), ""]


def own_port_sentences(scenes: dict) -> list[str]:
    """Per scene: what a request that carries its own port costs against one that uses the
    planner's default (medians of the whole request)."""
    lines = []
    for scene, data in scenes.items():
        s = data["ours"]["summaries"]
        base = s.get("rrt_connect", {}).get("planning_time")
        own, new = (s.get(key, {}).get("planning_time") for key in (OWN_PORT, NEW_PORT))
        if not (base and own and new):
            continue
        setups = [stat(s[key], "phase_setup", scale=1e3) for key in ("rrt_connect", NEW_PORT)]
        lines.append(
            f"- {scene}: a request with its own port takes {own['median'] * 1e3:.3g} ms, "
            f"{own['median'] / base['median']:.2f}x the request with the default port "
            f"({base['median'] * 1e3:.3g} ms); with a port the planner has not met "
            f"{new['median'] * 1e3:.3g} ms ({new['median'] / base['median']:.2f}x; setup "
            f"{setups[1]} ms against {setups[0]} ms)."
        )
    return lines


HARD_SERIES = (  # label in the report, trials key: the scene's port as default, then as requests
    ("default port", "rrt_connect"),
    ("own port", OWN_PORT),
    ("new port", NEW_PORT),
)


def _ratio(peer: dict | None, ours: dict) -> float | None:
    """OMPL's search time over our whole request (medians), when both solved."""
    if not peer or not peer["search_time"] or not ours or not ours["planning_time"]:
        return None
    return peer["search_time"]["median"] / ours["planning_time"]["median"]


def hard_row(row: dict) -> tuple[str, dict[str, float | None]]:
    s, ompl = row["summaries"], row["summaries"].get(OMPL_PEER)
    ratios = {label: _ratio(ompl, s.get(key)) for label, key in HARD_SERIES}
    cells = [
        row["scene"],
        f"{row['tolerance'] * 1e3:.1f}",
        f"{row['separation']:.2f}",
        f"{row['line_miss'] * 1e3:.0f}",
        f"{s['rrt_connect']['success_rate']:.0%}",
        *(stat(s[key], "planning_time", scale=1e3) if key in s else "-" for _, key in HARD_SERIES),
        f"{ompl['success_rate']:.0%}" if ompl else "-",
        stat(ompl, "search_time", scale=1e3) if ompl else "-",
        *(f"{ratios[label]:.1f}x" if ratios[label] else "-" for label, _ in HARD_SERIES),
    ]
    return "| " + " | ".join(cells) + " |", ratios


def hard_section(rows: list[dict], target_ratio: float = 5.0) -> list[str]:
    """The harder scenes: ours (whole request; the scene's port as the planner's default, and
    sent in the requests to a node's planner) against OMPL's atlas RRTConnect (its search
    alone)."""
    labels = [label for label, _ in HARD_SERIES]
    lines = [
        f"## Harder scenes ({len(rows)}, generated from a fixed seed: bench/hard.py)",
        "",
        "rrt_connect's whole request with the scene's port as the planner's default (default "
        "port), and as requests that carry it to a planner of the base scene: one that has met "
        "the port (own port) or one that has not (new port: its checkers built in the request).",
        "",
        "| scene | tolerance [mm] | start-goal [rad] | straight line off the RCM [mm] | "
        "rrt_connect success | "
        + " | ".join(f"{label} [ms]" for label in labels)
        + " | OMPL AT RRTConnect success | OMPL AT search [ms] | "
        + " | ".join(f"OMPL / {label}" for label in labels)
        + " |",
        "|---|---|---|---|---|" + "---|" * (2 * len(labels) + 2),
    ]
    ratios = {label: [] for label in labels}
    for row in rows:
        line, found = hard_row(row)
        lines.append(line)
        for label, ratio in found.items():
            if ratio is not None:
                ratios[label].append(ratio)
    return [
        *lines,
        "",
        *hard_sentences(rows, ratios, target_ratio),
        "",
        *_rates_table(rows),
        "",
    ]


def _solved(summaries: list[dict]) -> tuple[int, int, list[float]]:
    """Solved and run trials over scenes, and the scenes' median whole requests [s] (the
    search's for OMPL)."""
    solved = sum(round(s["success_rate"] * s["trials"]) for s in summaries)
    times = [s.get("planning_time") or s.get("search_time") for s in summaries]
    return solved, sum(s["trials"] for s in summaries), [t["median"] for t in times if t]


def hard_sentences(rows: list[dict], ratios: dict[str, list[float]], target: float) -> list[str]:
    lines = []
    for label, key in HARD_SERIES:
        solved, trials, medians = _solved(
            [r["summaries"][key] for r in rows if key in r["summaries"]]
        )
        head = f"- rrt_connect ({label}) solved {solved} of {trials} trials"
        lines.append(
            f"{head}; whole request {np.median(medians) * 1e3:.2f} ms (median of the scenes' "
            f"medians, {min(medians) * 1e3:.2f} to {max(medians) * 1e3:.2f} ms)."
            if medians
            else f"{head}."
        )
        found = ratios[label]
        if found:
            lines.append(
                f"  Its whole request is at least {target:g}x faster than OMPL AT RRTConnect's "
                f"search on {sum(r >= target for r in found)} of {len(found)} scenes (smallest "
                f"ratio {min(found):.1f}x, median {np.median(found):.1f}x)."
            )
    return lines


def _rates_table(rows: list[dict]) -> list[str]:
    names = list(rows[0]["summaries"]) if rows else []
    lines = [
        "| planner | success over the harder scenes | whole request [ms] (median of the scenes' "
        "medians) |",
        "|---|---|---|",
    ]
    for name in names:
        solved, trials, medians = _solved([row["summaries"][name] for row in rows])
        median = f"{np.median(medians) * 1e3:.3g}" if medians else "-"
        lines.append(f"| {name} | {solved / trials:.0%} | {median} |")
    return lines

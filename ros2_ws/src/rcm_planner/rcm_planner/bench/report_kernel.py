"""The parts of `rcm bench`'s report that measure the compiled kernel: micro-benchmarks, where the
whole request's time goes, and the harder scenes against OMPL; every comparing sentence generated
from the numbers."""

from __future__ import annotations

import numpy as np

from .hard import OMPL_PEER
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


def phase_table(scenes: dict) -> list[str]:
    """Where a whole request's time goes, per scene and planner (medians over solved trials)."""
    lines = [
        "## Where the whole request goes (medians, ms)",
        "",
        "| scene | planner | whole request | search | shortcut | densify | timing | metrics |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for scene, data in scenes.items():
        for name, s in data["ours"]["summaries"].items():
            cells = [stat(s, key, scale=1e3) for key in ("planning_time", *PHASE_KEYS)]
            lines.append(f"| {scene} | {name} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def _hard_row(row: dict) -> tuple[str, float | None]:
    s, ompl = row["summaries"], row["summaries"].get(OMPL_PEER)
    ours = s["rrt_connect"]["planning_time"]
    peer = ompl["search_time"] if ompl else None
    ratio = peer["median"] / ours["median"] if ours and peer else None
    cells = [
        row["scene"],
        f"{row['tolerance'] * 1e3:.1f}",
        f"{row['separation']:.2f}",
        f"{row['line_miss'] * 1e3:.0f}",
        f"{s['rrt_connect']['success_rate']:.0%}",
        stat(s["rrt_connect"], "planning_time", scale=1e3),
        f"{ompl['success_rate']:.0%}" if ompl else "-",
        stat(ompl, "search_time", scale=1e3) if ompl else "-",
        f"{ratio:.1f}x" if ratio else "-",
    ]
    return "| " + " | ".join(cells) + " |", ratio


def hard_section(rows: list[dict], target_ratio: float = 5.0) -> list[str]:
    """The harder scenes: ours (whole request) against OMPL's atlas RRTConnect (its search
    alone)."""
    lines = [
        f"## Harder scenes ({len(rows)}, generated from a fixed seed: bench/hard.py)",
        "",
        "| scene | tolerance [mm] | start-goal [rad] | straight line off the RCM [mm] | "
        "rrt_connect success | "
        "rrt_connect whole request [ms] | OMPL AT RRTConnect success | OMPL AT search [ms] "
        "| OMPL / ours |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ratios = []
    for row in rows:
        line, ratio = _hard_row(row)
        lines.append(line)
        ratios.append(ratio)
    return [
        *lines,
        "",
        *_hard_sentences(rows, [r for r in ratios if r is not None], target_ratio),
        "",
        *_rates_table(rows),
        "",
    ]


def _hard_sentences(rows: list[dict], ratios: list[float], target: float) -> list[str]:
    solved = [t["success"] for row in rows for t in row["trials"]["rrt_connect"]]
    wholes = [
        t["planning_time"] for row in rows for t in row["trials"]["rrt_connect"] if t["success"]
    ]
    lines = [
        f"- rrt_connect solved {sum(solved)} of {len(solved)} trials; median whole request "
        f"{np.median(wholes) * 1e3:.2f} ms."
        if wholes
        else "- rrt_connect solved no trial."
    ]
    if ratios:
        lines.append(
            f"- The whole request is at least {target:g}x faster than OMPL AT "
            "RRTConnect's search on "
            f"{sum(r >= target for r in ratios)} of {len(ratios)} scenes (smallest "
            f"ratio {min(ratios):.1f}x, "
            f"median {np.median(ratios):.1f}x)."
        )
    return lines


def _rates_table(rows: list[dict]) -> list[str]:
    names = list(rows[0]["summaries"]) if rows else []
    lines = [
        "| planner | success over the harder scenes | whole request [ms] (median of solved) |",
        "|---|---|---|",
    ]
    for name in names:
        trials = [t for row in rows for t in row["trials"][name]]
        times = [t.get("planning_time", t.get("search_time")) for t in trials if t["success"]]
        median = f"{np.median(times) * 1e3:.3g}" if times else "-"
        lines.append(
            f"| {name} | {sum(t['success'] for t in trials) / len(trials):.0%} | {median} |"
        )
    return lines

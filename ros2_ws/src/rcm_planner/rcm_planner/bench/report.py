"""The report of `rcm bench` (README_table.md): tables and the sentences that compare numbers, all
generated from the measured numbers."""

from __future__ import annotations

import math

import numpy as np

from .report_kernel import hard_section, micro_table, phase_table
from .scene_change import mesh_lines
from .scenes import SCALING_SCENE
from .stats import stat, time_key

# The seed report's Fig. 7 to 10 claims, checked against our seed_report numbers.
SEED_RRT_TIME = 10.0  # s
SEED_STAR_DISTANCE = 0.001  # rad


def planner_table(entries: dict[str, dict]) -> str:
    """entries: label -> summary."""
    rows = [
        "| planner | success | search [ms] | planning [ms] | first solution [ms] | nodes | "
        "raw path [rad] "
        "| raw to goal [rad] | raw max RCM [mm] | final path [rad] | final max RCM [mm] | "
        "certified |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, s in entries.items():
        certified = "-" if s["certified_rate"] is None else f"{s['certified_rate']:.0%}"
        rows.append(
            f"| {label} | {s['success_rate']:.0%} | {stat(s, 'search_time', scale=1e3)} | "
            f"{stat(s, 'planning_time', scale=1e3)} | "
            f"{stat(s, 'time_to_first_solution', scale=1e3)} | "
            f"{stat(s, 'nodes', fmt='.0f')} | {stat(s, 'raw_path_length', fmt='.4f')} | "
            f"{stat(s, 'raw_distance_to_goal', fmt='.2e')} | "
            f"{stat(s, 'raw_max_rcm_error', 'max', 1e3, '.3f')} | "
            f"{stat(s, 'path_length', fmt='.4f')} | "
            f"{stat(s, 'max_rcm_error', 'max', 1e3, '.3f')} | {certified} |"
        )
    return "\n".join(rows)


def seed_claims(summaries: dict[str, dict]) -> list[str]:
    """The seed report's claims (Fig. 7 to 10) next to our seed_report numbers."""
    lines = []
    rrt = summaries.get("rrt")
    if rrt and rrt["planning_time"]:
        worst = rrt["planning_time"]["max"]
        lines.append(
            f"- RRT plans in under {SEED_RRT_TIME:g} s: "
            f"{'yes' if worst < SEED_RRT_TIME else 'NO'} "
            f"(slowest of {rrt['trials']}: {worst:.3f} s whole pipeline, success "
            f"{rrt['success_rate']:.0%})"
        )
    for name in ("rrt_star", "informed_rrt_star"):
        s = summaries.get(name)
        if s and s["raw_distance_to_goal"]:
            lines.append(
                f"- {name} ends about {SEED_STAR_DISTANCE:g} rad from the goal after "
                "300 iterations: "
                f"median {s['raw_distance_to_goal']['median']:.2g} rad, "
                f"p90 {s['raw_distance_to_goal']['p90']:.2g} rad"
            )
    lengths = {
        n: summaries[n]["raw_path_length"]["median"]
        for n in ("informed_rrt_star", "rrt_star", "rrt")
        if n in summaries and summaries[n]["raw_path_length"]
    }
    if len(lengths) == 3:
        holds = lengths["informed_rrt_star"] < lengths["rrt_star"] < lengths["rrt"]
        lines.append(
            "- raw path length IRRT* < RRT* < RRT: "
            + ("yes" if holds else "NO")
            + " (medians: "
            + ", ".join(f"{n} {v:.4f} rad" for n, v in lengths.items())
            + ")"
        )
    return lines


def comparison_table(ours: dict[str, dict], ompl: dict) -> str:
    rows = [
        "| OMPL planner | vs ours | OMPL success | ours success | time measure | OMPL [ms] "
        "| ours [ms] "
        "| ours / OMPL | OMPL raw path [rad] | ours raw path [rad] | OMPL max RCM [mm] | "
        "OMPL certified "
        "| validity checks | constraint evals |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for entry in ompl.values():
        if "skipped" in entry:
            continue
        counterpart = entry["parameters"]["counterpart"]
        s, o = entry["summary"], ours.get(counterpart) or {}
        key = time_key(entry)
        measure = "first solution" if key == "time_to_first_solution" else "search"
        ompl_time = s[key]["median"] if s[key] else None
        our_time = o[key]["median"] if o.get(key) else None
        ratio = f"{our_time / ompl_time:.3g}" if ompl_time and our_time else "-"
        certified = "-" if s["certified_rate"] is None else f"{s['certified_rate']:.0%}"
        checks = np.median(
            [t["validity_checks"] for t in entry["trials"] if "validity_checks" in t] or [math.nan]
        )
        evals = np.median(
            [t["constraint_calls"] for t in entry["trials"] if "constraint_calls" in t]
            or [math.nan]
        )
        rows.append(
            f"| {entry['label']} | {counterpart} | {s['success_rate']:.0%} | "
            f"{format(o['success_rate'], '.0%') if o else '-'} | {measure} | "
            f"{stat(s, key, scale=1e3)} | "
            f"{'-' if our_time is None else format(our_time * 1e3, '.3g')} | {ratio} | "
            f"{stat(s, 'raw_path_length', fmt='.4f')} | "
            f"{stat(o, 'raw_path_length', fmt='.4f')} | "
            f"{stat(s, 'raw_max_rcm_error', 'max', 1e3, '.3f')} | {certified} | "
            f"{checks:.0f} | "
            f"{evals:.0f} |"
        )
    return "\n".join(rows)


def faster_slower(ours: dict[str, dict], ompl: dict) -> list[str]:
    """One line per compared pair: who is faster by how much (median times, as in the table)."""
    lines = []
    for entry in ompl.values():
        if "skipped" in entry:
            continue
        s, o = entry["summary"], ours.get(entry["parameters"]["counterpart"]) or {}
        key = time_key(entry)
        if not (o.get(key) and s[key]):
            lines.append(
                f"- {entry['label']} vs {entry['parameters']['counterpart']}: no time "
                "to compare "
                f"(success OMPL {s['success_rate']:.0%}, ours "
                f"{format(o['success_rate'], '.0%') if o else 'not run'})"
            )
            continue
        ratio = o[key]["median"] / s[key]["median"]
        verdict = f"ours {1 / ratio:.1f}x faster" if ratio < 1 else f"ours {ratio:.1f}x slower"
        lines.append(
            f"- {entry['label']} vs {entry['parameters']['counterpart']}: {verdict} "
            f"({key.replace('_', ' ')})"
        )
    return lines


def scaling_table(scaling: dict) -> str:
    names = list(scaling["tolerance_mm"][0]["summaries"])
    blocks = []
    for study, title in (("tolerance_mm", "RCM tolerance [mm]"), ("obstacles", "spheres")):
        header = (
            f"| {title} | "
            + " | ".join(f"{n} success | {n} search median / p90 [ms]" for n in names)
            + " |"
        )
        rows = [header, "|---|" + "---|---|" * len(names)]
        for row in scaling[study]:
            cells = []
            for name in names:
                s = row["summaries"][name]
                cells += [
                    f"{s['success_rate']:.0%}",
                    f"{stat(s, 'search_time', scale=1e3)} / {stat(s, 'search_time', 'p90', 1e3)}",
                ]
            rows.append(f"| {row['value']} | " + " | ".join(cells) + " |")
        blocks.append("\n".join(rows))
    return "\n\n".join(blocks)


def _header(report: dict) -> list[str]:
    env, settings = report["environment"], report["settings"]
    return [
        f"# Benchmark (`rcm bench`{' --quick' if settings['quick'] else ''})",
        "",
        f"{env['date']}, {env['cpu']} ({env['cpus']} CPUs), Python {env['python']}, "
        f"OMPL {settings['ompl']['version'] if 'ompl' in settings else 'not used'}, commit "
        f"{env['commit']}; "
        f"{settings['trials']} trials per planner (seeds 1..{settings['trials']}), time "
        "limit "
        f"{settings['time_limit']:g} s. Load average at start {env['load_average'][0]:.2f}: "
        "other jobs on the machine make times noisy.",
        "",
        'Times are medians over solved trials; "raw" = the search path as the planner '
        "returned and "
        "validated it (ours: tree path; OMPL: solution path interpolated along its "
        'motions), "final" = our '
        "trajectory after shortcutting, densification and time parameterization. Max RCM "
        "error is the "
        "maximum over trials along the densely interpolated path (metrics.path_metrics).",
        "",
    ]


def _scene(scene: str, data: dict) -> list[str]:
    entries = dict(data["ours"]["summaries"])
    for entry in data.get("ompl", {}).values():
        if "summary" in entry:
            entries[entry["label"]] = entry["summary"]
    lines = [f"## {scene}", "", planner_table(entries), ""]
    if scene == "seed_report":
        lines += [
            "The seed report's claims (Fig. 7 to 10) against ours:",
            "",
            *seed_claims(data["ours"]["summaries"]),
            "",
        ]
    if "ompl" in data:
        skipped = {}
        for entry in data["ompl"].values():
            if "skipped" in entry:
                skipped.setdefault(entry["skipped"], []).append(
                    entry["label"].removeprefix("OMPL ")
                )
        lines += [
            f"### {scene}: ours vs OMPL",
            "",
            comparison_table(data["ours"]["summaries"], data["ompl"]),
            "",
            *faster_slower(data["ours"]["summaries"], data["ompl"]),
            "",
        ]
        lines += [
            f"Not run on {scene} ({', '.join(labels)}): {reason}."
            for reason, labels in skipped.items()
        ]
        lines += [""] if skipped else []
    return lines


def _scaling(s: dict) -> list[str]:
    return [
        f"## Scaling ({SCALING_SCENE}, {len(s['seeds'])} trials each)",
        "",
        "Search time vs RCM tolerance (no obstacles) and vs number of spheres (r = 3 to "
        "6 cm, "
        "placed 2 to 5 cm from the arm's links along the straight manifold path start -> "
        "goal, "
        "at least 1.5 cm from the arm everywhere on it; tolerance "
        f"{s['base_tolerance_mm']:g} mm). "
        f"OMPL: the fastest configurations of {SCALING_SCENE} that solved every trial "
        f"(overall and on a constrained space): {', '.join(s['ompl']) or 'not run'}.",
        "",
        scaling_table(s),
        "",
    ]


def _ompl_settings(report: dict) -> list[str]:
    settings = report["settings"]
    o = settings["ompl"]
    lines = [
        "## OMPL settings",
        "",
        f"OMPL {o['version']}: constraint = our rcm_residual / rcm_residual_jacobian "
        "(ambient 7, "
        f"codimension 2), projection tolerance {o['projection_tolerance']:g} m (what our "
        "projecting "
        "planner converges to), validity = our ValidityChecker.is_valid (the problem's "
        "RCM tolerance "
        "and checks), same start, goal and goal tolerance; time limit "
        f"{settings['time_limit']:g} s "
        f"per trial. Ranges: RRTConnect {o['connect_range']} rad (our rrt_connect's "
        "step); RRT family "
        f"{o['seed_range']} rad with goal bias {o['goal_bias']} on the real-vector space "
        "(the seed's, as "
        f"our seed planners), {o['connect_range']} rad with goal bias {o['goal_bias']} on "
        "the constrained "
        "spaces (a motion shorter than OMPL's delta 0.05 rad is not validity-checked "
        "there). "
        f"RRTstar / InformedRRTstar stop at their first solution (cost threshold infinite: "
        "time to first solution), then go on improving it until the median search time "
        "of our "
        "counterpart on that scene is spent: path quality at equal time (such "
        "time-limited runs "
        "do not repeat exactly; the others repeat seed by seed unless they hit the time "
        "limit).",
        "",
    ]
    if report.get("ompl_warnings"):
        lines += [
            "OMPL's warnings (ompl.log, each once):",
            "",
            *[f"- `{w}`" for w in report["ompl_warnings"]],
            "",
        ]
    return lines


def readme_table(report: dict) -> str:
    """The report (README_table.md): every table, and every comparison sentence generated from the
    measured numbers."""
    lines = _header(report)
    if "micro" in report:
        lines += micro_table(report["micro"])
    for scene in report["settings"]["scenes"]:
        lines += _scene(scene, report["scenes"][scene])
    lines += phase_table(report["scenes"])
    lines += mesh_lines(report)
    if "hard" in report:
        lines += hard_section(report["hard"])
    if "ompl_skipped" in report:
        lines += [f"OMPL part skipped: {report['ompl_skipped']}", ""]
    if "scaling" in report:
        lines += _scaling(report["scaling"])
    if "ompl" in report["settings"]:
        lines += _ompl_settings(report)
    return "\n".join(lines)

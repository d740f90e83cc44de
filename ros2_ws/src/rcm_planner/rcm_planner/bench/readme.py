"""The README's generated numbers: the benchmark's block, generated from a bench summary
(`bench_summary.json`, the report without its trials, which `rcm bench` writes beside bench.json).
`python scripts/readme_numbers.py` copies a run's summary to docs/ and rewrites the block;
tests/test_readme_numbers.py regenerates it from docs/bench_summary.json and compares, so the
README cannot state a number the run did not produce."""

from __future__ import annotations

from .report_kernel import hard_row, hard_sentences, own_port_sentences, phase_rows
from .runner import NEW_PORT, OURS
from .scene_change import mesh_lines
from .stats import stat, time_key

BENCH_BLOCK = "rcm bench"  # the README's block of these numbers (markers)
TABLE_SCENES = ("seed_strict", "seed_patient", "seed_patient_mesh")
PEERS = ("PJ", "AT", "TB", "RV")  # OMPL's spaces, RRTConnect on each in the tables
PHASE_ROWS = ("rrt_connect", NEW_PORT, "rrt_star")


def without_trials(report: dict) -> dict:
    """The report without its per-trial lists (what the README's numbers come from)."""
    if isinstance(report, dict):
        return {
            key: without_trials(value)
            for key, value in report.items()
            if not (key == "trials" and isinstance(value, (dict, list)))
        }
    if isinstance(report, list):
        return [without_trials(value) for value in report]
    return report


def _run_line(summary: dict) -> str:
    env, settings = summary["environment"], summary["settings"]
    ompl = settings["ompl"]["version"] if "ompl" in settings else "not run"
    return (
        f"A run of `rcm bench` ({env['date'][:10]}, commit {env['commit']}, {env['cpu']}, "
        f"{env['cpus']} CPUs, load {env['load_average'][0]:.2f} at its start; "
        f"{settings['trials']} seeds, time limit {settings['time_limit']:g} s, OMPL {ompl}; "
        f"{summary['elapsed'] / 60:.1f} minutes):"
    )


def _peers(data: dict) -> dict[str, dict]:
    """OMPL's RRTConnect summaries by space."""
    found = {}
    for entry in data.get("ompl", {}).values():
        space = entry["label"].split()[1]
        if entry["label"].endswith("RRTConnect") and "summary" in entry:
            found[space] = entry["summary"]
    return found


def _scene_table(scene: str, data: dict) -> list[str]:
    ours, peers = data["ours"]["summaries"], _peers(data)
    rows = [(f"**{n}**" if n == "rrt_connect" else n, ours[n]) for n in ours]
    rows += [(f"OMPL {space} RRTConnect", peers[space]) for space in PEERS if space in peers]
    lines = [
        f"`{scene}`:",
        "",
        "| planner | success | search [ms] | whole request [ms] | nodes | raw max RCM [mm] | "
        "final max RCM [mm] | certified |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, s in rows:
        certified = "-" if s["certified_rate"] is None else f"{s['certified_rate']:.0%}"
        lines.append(
            f"| {label} | {s['success_rate']:.0%} | {stat(s, 'search_time', scale=1e3)} | "
            f"{stat(s, 'planning_time', scale=1e3)} | {stat(s, 'nodes', fmt='.0f')} | "
            f"{stat(s, 'raw_max_rcm_error', 'max', 1e3, '.3f')} | "
            f"{stat(s, 'max_rcm_error', 'max', 1e3, '.3f')} | {certified} |"
        )
    return [*lines, ""]


def _ratio(peer: dict | None, ours: dict | None, ours_key: str, peer_key: str) -> float | None:
    if not (peer and ours and peer.get(peer_key) and ours.get(ours_key)):
        return None
    return peer[peer_key]["median"] / ours[ours_key]["median"]


def _connect_sentence(scene: str, data: dict) -> str:
    ours, peers = data["ours"]["summaries"]["rrt_connect"], _peers(data)
    search = {s: _ratio(peers.get(s), ours, "search_time", "search_time") for s in ("AT", "TB")}
    whole = {s: _ratio(peers.get(s), ours, "planning_time", "search_time") for s in ("AT", "TB")}
    if None in (*search.values(), *whole.values()):
        return f"- `{scene}`: OMPL's AT / TB RRTConnect did not run or solve: no ratio."
    return (
        f"- `{scene}`: rrt_connect's search is {search['AT']:.0f}x faster than OMPL Atlas "
        f"RRTConnect's and {search['TB']:.0f}x than TangentBundle's; its whole request "
        f"({ours['planning_time']['median'] * 1e3:.2f} ms) against their search alone: "
        f"{whole['AT']:.1f}x Atlas, {whole['TB']:.1f}x TangentBundle."
    )


def _seed_planner_sentence(scene: str, data: dict) -> str:
    """The seed planners against OMPL's RRT family on the constrained spaces."""
    ours, ratios = data["ours"]["summaries"], []
    for entry in data.get("ompl", {}).values():
        counterpart = entry["parameters"]["counterpart"]
        space = entry["label"].split()[1]
        if "summary" not in entry or counterpart == "rrt_connect" or space not in ("AT", "TB"):
            continue
        key = time_key(entry)
        ratio = _ratio(entry["summary"], ours.get(counterpart), key, key)
        ratios += [] if ratio is None else [ratio]
    if not ratios:
        return f"- `{scene}`: no OMPL RRT family run to compare the seed planners with."
    return (
        f"- `{scene}`: the seed planners ({', '.join(OURS[:3])}) reach their first solution "
        f"{min(ratios):.1f}-{max(ratios):.1f}x sooner than OMPL's RRT, RRT* and Informed RRT* on "
        "the atlas and tangent-bundle spaces."
    )


def _phase_table(scenes: dict) -> list[str]:
    return [
        "Where a request's time goes (medians, ms; the report has every planner and scene):",
        "",
        *phase_rows({scene: scenes[scene] for scene in TABLE_SCENES}, PHASE_ROWS),
        "",
    ]


def _hard_lines(rows: list[dict]) -> list[str]:
    tolerances = [row["tolerance"] * 1e3 for row in rows]
    separations = [row["separation"] for row in rows]
    ratios = {}
    for row in rows:
        for label, ratio in hard_row(row)[1].items():
            ratios.setdefault(label, []).extend([] if ratio is None else [ratio])
    return [
        f"Harder scenes (`bench/hard.py`: {len(rows)} generated from a fixed seed, ports around "
        f"the workspace, tolerances {min(tolerances):.0f}-{max(tolerances):.0f} mm, start and "
        f"goal {min(separations):.1f}-{max(separations):.1f} rad apart); `default port`: the "
        "scene's port as the planner's default, `own port` / `new port`: requests that carry "
        "it to a planner of the base scene that has / has not met it:",
        "",
        *hard_sentences(rows, ratios, 5.0),
        "",
    ]


def _micro_line(micro: dict) -> str:
    parts = []
    for scene, calls in micro.items():
        cells = ", ".join(
            f"{call} {times['kernel'] * 1e6:.2g} / {times['reference'] * 1e6:.3g} us"
            for call, times in calls.items()
        )
        parts.append(f"`{scene}`: {cells}")
    return (
        "Micro-benchmarks (medians per call, kernel / Python reference): " + "; ".join(parts) + "."
    )


def excerpt(summary: dict) -> str:
    """The README's block (without its markers) for a bench summary."""
    scenes = summary["scenes"]
    lines = [_run_line(summary), ""]
    for scene in TABLE_SCENES:
        lines += _scene_table(scene, scenes[scene])
    lines += [_connect_sentence(scene, scenes[scene]) for scene in TABLE_SCENES]
    lines += [_seed_planner_sentence(scene, scenes[scene]) for scene in TABLE_SCENES]
    lines += [*own_port_sentences({s: scenes[s] for s in TABLE_SCENES}), ""]
    lines += _hard_lines(summary["hard"]) if summary.get("hard") else []
    lines += _phase_table(scenes)
    if "micro" in summary:
        lines += [_micro_line(summary["micro"]), ""]
    lines += mesh_lines(summary)
    return "\n".join(lines).rstrip() + "\n"


def markers(name: str) -> tuple[str, str]:
    """The lines that open and close the README's generated block `name`."""
    return (
        f"<!-- begin: {name} (scripts/readme_numbers.py writes it from docs/) -->",
        f"<!-- end: {name} -->",
    )


def _span(text: str, name: str) -> tuple[int, int]:
    begin, end_marker = markers(name)
    start, end = text.find(begin), text.find(end_marker)
    if start < 0 or end < start:
        raise ValueError(f"the README has no block between {begin!r} and {end_marker!r}")
    return start + len(begin) + 1, end


def replace_block(text: str, name: str, new: str) -> str:
    """text with its block `name` replaced by `new` (ValueError without its markers)."""
    start, end = _span(text, name)
    return text[:start] + new + text[end:]


def block(text: str, name: str) -> str:
    """What text holds in its block `name`."""
    start, end = _span(text, name)
    return text[start:end]

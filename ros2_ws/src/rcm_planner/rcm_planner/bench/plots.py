"""Figures of `rcm bench`: box plots like the seed report's Fig. 7 to 10 (one figure per metric,
every planner side by side, ours and OMPL's) and the scaling study. PNG, matplotlib's Agg backend
(headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
from matplotlib.patches import Patch  # noqa: E402

# (trial key, axis label, scale factor, y scale). The seed's four metrics first; distances to the
# goal can be exactly 0 (RRT-Connect joins the goal tree), hence symlog there.
METRICS = (
    ("search_time", "planning time: search alone [s]", 1.0, "log"),
    ("raw_distance_to_goal", "distance to goal [rad]", 1.0, "symlog"),
    ("nodes", "nodes in the tree(s)", 1.0, "log"),
    ("raw_path_length", "raw search path length [rad]", 1.0, "linear"),
    ("raw_max_rcm_error", "max RCM error along the dense path [mm]", 1e3, "linear"),
    ("time_to_first_solution", "time to first solution [s]", 1.0, "log"),
)
OURS_COLOUR = "tab:blue"
SPACE_COLOURS = {"PJ": "tab:orange", "AT": "tab:green", "TB": "tab:red", "RV": "tab:purple"}
LEGEND = {
    "ours": OURS_COLOUR,
    "OMPL PJ: projected": SPACE_COLOURS["PJ"],
    "OMPL AT: atlas": SPACE_COLOURS["AT"],
    "OMPL TB: tangent bundle": SPACE_COLOURS["TB"],
    "OMPL RV: real vector, rejecting": SPACE_COLOURS["RV"],
}


def _series(scene: dict) -> list[tuple[str, str, list[dict]]]:
    """(label, colour, trials) of every planner that ran on the scene."""
    series = [(name, OURS_COLOUR, trials) for name, trials in scene["ours"]["trials"].items()]
    for entry in scene.get("ompl", {}).values():
        if "trials" in entry:
            series.append(
                (
                    entry["label"].removeprefix("OMPL "),
                    SPACE_COLOURS[entry["parameters"]["space_key"]],
                    entry["trials"],
                )
            )
    return series


def box_plot(
    scene_name: str, scene: dict, key: str, label: str, scale: float, yscale: str, path: Path
) -> Path:
    series = _series(scene)
    figure, axes = plt.subplots(figsize=(max(6.0, 0.55 * len(series) + 2.0), 4.8))
    values, labels, colours = [], [], []
    for name, colour, trials in series:
        solved = [t for t in trials if t["success"]]
        values.append([t[key] * scale for t in solved if t.get(key) is not None])
        labels.append(f"{name} ({len(solved) / len(trials):.0%})" if trials else name)
        colours.append(colour)
    boxes = axes.boxplot(
        [v if v else [float("nan")] for v in values], patch_artist=True, widths=0.6
    )
    for patch, colour in zip(boxes["boxes"], colours):
        patch.set_facecolor(colour)
        patch.set_alpha(0.45)
    axes.set_xticks(range(1, len(labels) + 1), labels, rotation=50, ha="right", fontsize=8)
    if yscale == "symlog":
        axes.set_yscale("symlog", linthresh=1e-6)
        top = max((v for vs in values for v in vs), default=1.0)
        axes.set_ylim(0.0, 3.0 * top if top > 0 else 1.0)
    elif yscale == "log" and any(v > 0 for vs in values for v in vs):
        axes.set_yscale("log")
    axes.set_ylabel(label)
    axes.set_title(f"{scene_name}: {label} (solved trials; success rate in brackets)", fontsize=10)
    axes.grid(axis="y", alpha=0.3)
    shown = set(colours)
    axes.legend(
        handles=[
            Patch(facecolor=c, alpha=0.45, label=name) for name, c in LEGEND.items() if c in shown
        ],
        fontsize=7,
        loc="best",
    )
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def scaling_plot(scaling: dict, path: Path) -> Path:
    figure, panels = plt.subplots(1, 2, figsize=(11, 4.2))
    for axes, study, xlabel in (
        (panels[0], "tolerance_mm", "RCM tolerance [mm]"),
        (panels[1], "obstacles", "number of spheres"),
    ):
        rows = scaling[study]
        for name in rows[0]["summaries"]:
            points = [(row["value"], row["summaries"][name]["search_time"]) for row in rows]
            points = [(x, s) for x, s in points if s is not None]
            if points:
                axes.plot(
                    [x for x, _ in points],
                    [s["median"] for _, s in points],
                    marker="o",
                    label=name,
                )
        axes.set_xlabel(xlabel)
        axes.set_ylabel("search time, median of solved [s]")
        axes.set_yscale("log")
        axes.grid(alpha=0.3)
        if study == "tolerance_mm":
            axes.set_xscale("log")
            axes.set_xticks([row["value"] for row in rows], [str(row["value"]) for row in rows])
            axes.minorticks_off()
            axes.invert_xaxis()  # tighter to the right
        axes.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def plot_all(report: dict, out: Path) -> list[Path]:
    figures = []
    for scene_name, scene in report["scenes"].items():
        stem = Path(scene_name).stem
        for key, label, scale, yscale in METRICS:
            figures.append(
                box_plot(stem, scene, key, label, scale, yscale, out / f"{stem}_{key}.png")
            )
    if "scaling" in report:
        figures.append(scaling_plot(report["scaling"], out / "scaling.png"))
    return figures

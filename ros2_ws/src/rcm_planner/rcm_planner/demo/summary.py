"""What a demo run measured, as out/demo/summary.json (the report without the measured samples),
and the README's demo block made from it. `python scripts/readme_numbers.py` copies a run's
summary to docs/demo_summary.json and rewrites the block; tests/test_readme_numbers.py
regenerates the block from docs/ and compares, so the README states what a run printed."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from ..bench.runner import environment
from .comparison import comparison_sentences, comparison_table, shortest_possible
from .report import DemoReport, hybrid_table, results_table, safety_margins

DEMO_BLOCK = "demo"  # the README's block of these numbers (markers)


def _public(entries: list[dict]) -> list[dict]:
    """Without the measured samples behind the plots ("_" keys) and the videos' files."""
    return [
        {k: v for k, v in e.items() if not k.startswith("_") and k != "video"} for e in entries
    ]


def demo_summary(report: DemoReport, seconds: float) -> dict:
    env = environment()
    return {
        "date": env["date"],
        "commit": env["commit"],
        "cpus": os.cpu_count(),
        "seconds": seconds,
        "problem": report.problem.name,
        "tolerance": report.problem.constraint.tolerance,
        "shortest_possible": shortest_possible(report.problem),
        "star": report.star,
        "comparison": report.comparison,
        "executed": _public(report.rows),
        "runs": _public(report.runs),
    }


def write_summary(out: Path, report: DemoReport, started: float) -> None:
    summary = demo_summary(report, time.monotonic() - started)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))


def readme_excerpt(summary: dict) -> str:
    """The README's demo block for a run's summary."""
    comparison, executed, runs = summary["comparison"], summary["executed"], summary["runs"]
    sentences = comparison_sentences(comparison, summary["shortest_possible"], summary["star"])
    return "\n".join(
        [
            f"A run of `make demo` ({summary['date'][:10]}, commit {summary['commit']}, "
            f"{summary['cpus']} CPUs, {summary['seconds']:.0f} s in all):",
            "",
            comparison_table(comparison),
            "",
            sentences,
            "",
            "One plan of each, executed (seed 1):",
            "",
            results_table(executed),
            "",
            hybrid_table(runs),
            "",
            safety_margins(executed, runs, summary["tolerance"]),
            "",
        ]
    )

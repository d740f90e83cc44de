"""Micro-benchmarks of `rcm bench`: the compiled kernel's hot calls beside the Python reference's,
in the same run (medians per call). Configuration checks run over distinct configurations near the
RCM manifold (the reference keeps a cache: distinct ones defeat it); the batched figure is per
configuration of one is_valid_many call, the per-call one includes the binding; the edge figure
is the kernel's check_edge (its verdict, without the reference's report of a failed edge)."""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

from ..core import native, project_to_rcm

EDGE_LENGTH = 0.15  # rad


def per_item(function, items, repeats: int = 3) -> float:
    """Median over `repeats` of the time per item [s] of calling function on every item."""
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        for item in items:
            function(item)
        times.append((time.perf_counter() - started) / len(items))
    return statistics.median(times)


def near_manifold(kernel, start: np.ndarray, count: int, rng) -> np.ndarray:
    """Valid configurations on the RCM manifold around `start`, nudged off it by ~0.1 mrad."""
    qs = []
    while len(qs) < count:
        projected = kernel.project(start + rng.normal(scale=0.3, size=7))
        if projected.converged and kernel.is_valid(projected.q):
            qs.append(projected.q + rng.normal(scale=1e-4, size=7))
    return np.array(qs)


def manifold_edges(kernel, qs, rng) -> list[tuple[np.ndarray, np.ndarray]]:
    """Edges of EDGE_LENGTH from each of qs to a random neighbour on the manifold."""
    edges = []
    for q0 in qs:
        step = rng.normal(size=7)
        projected = kernel.project(q0 + EDGE_LENGTH * step / np.linalg.norm(step))
        if projected.converged:
            edges.append((q0, projected.q))
    return edges


def micro_benchmarks(planner, configurations: int, seed: int = 0) -> dict[str, dict[str, float]]:
    """Per call [s], kernel and reference: configuration check (batched / one call), certified
    edge, projection, on `planner`'s problem with every check on."""
    rng = np.random.default_rng(seed)
    checker = planner.checker()
    kernel = native.NativeChecker.from_checker(checker)
    qs = near_manifold(kernel, planner.problem.start, configurations, rng)
    reference_count = max(1, configurations // 5)
    batch = per_item(lambda _: kernel.is_valid_many(qs), [None], 5) / len(qs)
    edges = manifold_edges(kernel, qs[: max(1, configurations // 10)], rng)
    data = planner.robot.create_data()
    point = planner.problem.constraint.point
    starts = qs[: len(edges)] + rng.normal(scale=0.05, size=(len(edges), 7))
    return {
        "configuration check, batched": {
            "kernel": batch,
            "reference": per_item(checker.is_valid, qs[:reference_count], 1),
        },
        "configuration check, one call": {
            "kernel": per_item(kernel.is_valid, qs),
            "reference": per_item(checker.is_valid, qs[-reference_count:], 1),
        },
        f"certified {EDGE_LENGTH:g} rad edge": {
            # The kernel's verdict alone: NativeChecker.check_edge adds the reference's report
            # of a failed edge (milliseconds on a mesh body), which the planners do not ask for.
            "kernel": per_item(lambda e: kernel.native.check_edge(*e), edges),
            "reference": per_item(
                lambda e: checker.check_edge(*e), edges[: reference_count // 10 + 1], 1
            ),
        },
        "projection onto the RCM": {
            "kernel": per_item(kernel.project, starts),
            "reference": per_item(
                lambda q: project_to_rcm(data, q, point), starts[: reference_count // 5 + 1], 1
            ),
        },
    }


def python_twin(planner):
    """The same planner with the Python reference instead of the kernel (whole-request figures)."""
    return type(planner)(replace(planner.settings, kernel="python"), planner.robot)

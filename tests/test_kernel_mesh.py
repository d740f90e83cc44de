"""The kernel's mesh queries one by one on the shipped torso: the exact ones against the Python
reference (coal's distance, the winding number's side), the fast bounds (the hint grid's, the
mesh box's) against the exact ones, on random points and segments in and around the body."""

from __future__ import annotations

import numpy as np
import pytest

import rcm_kernel
from rcm_planner.core import load_problem

POINTS, SEGMENTS = 1500, 3000


@pytest.fixture(scope="module")
def torso():
    problem = load_problem("seed_patient_mesh")
    return next(o for o in problem.obstacles if o.is_patient).mesh_body


def _near(torso, count: int, rng) -> np.ndarray:
    """Points around the body: a third anywhere in its box grown by 10 cm, the rest within 5 cm
    of its surface (vertices moved along random directions)."""
    low, high = torso.vertices.min(axis=0) - 0.1, torso.vertices.max(axis=0) + 0.1
    anywhere = rng.uniform(low, high, size=(count // 3, 3))
    picked = torso.vertices[rng.integers(len(torso.vertices), size=count - len(anywhere))]
    direction = rng.normal(size=picked.shape)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return np.vstack([anywhere, picked + direction * rng.uniform(0.0, 0.05, (len(picked), 1))])


def _queries(torso, points, segments) -> dict:
    return rcm_kernel.mesh_queries(
        torso.vertices, torso.triangles.astype(float), points, segments.reshape(-1, 6)
    )


def test_signed_distances_match_the_reference_and_their_bounds_keep_side_and_size(torso):
    rng = np.random.default_rng(7)
    points = _near(torso, POINTS, rng)
    found = _queries(torso, points, np.zeros((0, 6)))
    exact, bound = found["signed_distance"], found["signed_distance_bound"]
    reference = np.array([torso.signed_distance(x) for x in points])
    assert np.allclose(exact, reference, atol=1e-9)
    assert np.all(np.sign(bound) == np.sign(exact))
    assert np.all(np.abs(bound) <= np.abs(exact) + 1e-12)
    # The bound is the exact value near the surface and a grid step or more of margin elsewhere.
    step = found["grid_step"]
    approximate = bound != exact
    assert np.all(np.abs(bound[approximate]) >= step - 1e-12)
    assert 0 < approximate.sum() < len(points)


def test_segment_bounds_never_exceed_the_exact_distance(torso):
    rng = np.random.default_rng(8)
    starts = _near(torso, SEGMENTS, rng)
    direction = rng.normal(size=starts.shape)
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    ends = starts + direction * rng.uniform(0.01, 0.4, (len(starts), 1))
    found = _queries(torso, np.zeros((0, 3)), np.hstack([starts, ends]))
    exact, grid = found["segment_distance"], found["grid_bound"]
    assert np.all(grid <= exact + 1e-12)
    assert np.all(found["box_bound"] <= exact + 1e-12)
    # On the grid (the mesh's box), within 2.25 grid steps of the exact (twice a node's offset,
    # at most 0.87 steps, plus half a piece): tight enough to certify with.
    low, high = torso.vertices.min(axis=0), torso.vertices.max(axis=0)
    on_grid = np.all((starts >= low) & (starts <= high) & (ends >= low) & (ends <= high), axis=1)
    assert on_grid.sum() > 100
    assert np.all(exact[on_grid] - grid[on_grid] <= 2.25 * found["grid_step"])
    crossing = found["first_crossing"]
    for k in rng.choice(len(starts), 200, replace=False):
        reference = torso.first_crossing(starts[k], ends[k])
        assert (crossing[k] < 0) == (reference is None)
        assert reference is None or abs(crossing[k] - reference) < 1e-9
    assert np.all(exact[crossing >= 0] == 0.0)  # a segment that crosses is at distance 0

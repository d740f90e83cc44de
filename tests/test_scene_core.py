"""The planning scene without ROS nodes: changes applied all or none, the patient body's move
carrying the port, a planner per scene (one made before a change keeps planning in its scene),
the arm-overlap check, SceneObject messages to shapes and back for every kind, and mesh
obstacles in problem files (files beside them, scaled; bad ones refused; inside tests)."""

import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from test_planning_scene import BUMP

from iiwa_needle_description import Shape, matrix_rpy, rpy_matrix
from rcm_planner.core import PlanRequest, RcmPlanner, ValidityChecker, load_problem
from rcm_planner.core.obstacles import ObstacleError, parse_obstacles
from rcm_planner.core.planning_scene import Operation, SceneChange, arm_overlap
from rcm_planner.core.problem import ProblemError
from rcm_planner.ros.scene_conversions import change_from_msg, object_of_shape


@pytest.fixture(scope="module")
def planner():
    return RcmPlanner()


BUMP_ENTRY = {"name": "bump", "type": "sphere", "center": BUMP["position"]}
BUMP_ENTRY["radius"] = BUMP["dimensions"][0]


def _bump() -> Shape:
    return Shape.from_dict(BUMP_ENTRY)


def test_bump_blocks_the_goal_and_clears_the_start(planner):
    bump = parse_obstacles([BUMP_ENTRY])
    assert arm_overlap(planner.robot, planner.checks, bump, planner.problem.start) == ""
    assert "bump / iiwa_link_6_0" in arm_overlap(
        planner.robot, planner.checks, bump, planner.problem.goal
    )


def test_changes_apply_in_order_all_or_none(planner):
    scene = planner.scene
    added = scene.applied([SceneChange(Operation.ADD, "bump", shape=_bump())])
    assert added.names == ("table", "torso", "bump") and added.version == 1
    moved = added.applied(
        [SceneChange(Operation.MOVE, "bump", position=np.zeros(3), rotation=np.eye(3))]
    )
    assert np.allclose(moved.obstacles[-1].shape.center, 0.0)
    replaced = moved.applied([SceneChange(Operation.ADD, "bump", shape=_bump())])
    assert replaced.names == added.names and replaced.version == 3
    with pytest.raises(ObstacleError, match="the scene has no object of that id"):
        added.applied([SceneChange(Operation.REMOVE, "bump"), SceneChange(Operation.MOVE, "bump")])
    assert added.names == ("table", "torso", "bump")  # unchanged by the refusal
    with pytest.raises(ObstacleError, match="no objects given"):
        scene.applied([])


def test_a_moved_patient_carries_the_port(planner):
    scene = planner.scene
    torso = next(o.shape for o in scene.obstacles if o.is_patient)
    turn = rpy_matrix([0.0, 0.0, 0.1])
    offset = np.array([0.02, -0.01, 0.0])
    moved = scene.applied(
        [
            SceneChange(
                Operation.MOVE,
                "torso",
                position=torso.position + offset,
                rotation=turn @ torso.rotation,
            )
        ]
    )
    port = moved.constraint
    expected = torso.position + offset + turn @ (scene.constraint.point - torso.position)
    assert np.allclose(port.point, expected)
    assert np.allclose(port.outward_normal, turn @ scene.constraint.outward_normal)
    carried = planner.with_scene(moved)  # the port fits the moved body: the checks accept it
    assert np.allclose(carried.default_constraint.point, expected)


def test_a_mesh_patient_moved_at_run_time_carries_its_port_and_plans():
    mesh_planner = RcmPlanner(problem=load_problem("seed_patient_mesh"))
    torso = next(o.shape for o in mesh_planner.scene.obstacles if o.is_patient)
    offset = np.array([0.0, 0.003, -0.002])  # the start and goal stay within the tolerance
    moved = mesh_planner.with_scene(
        mesh_planner.scene.applied(
            [
                SceneChange(
                    Operation.MOVE,
                    "torso",
                    position=torso.position + offset,
                    rotation=torso.rotation,
                )
            ]
        )
    )
    port = mesh_planner.default_constraint.point + offset
    assert np.allclose(moved.default_constraint.point, port)
    problem = mesh_planner.problem
    result = moved.plan(PlanRequest(start=problem.start, goal=problem.goal, seed=1))
    assert result.success, result.message


def test_a_planner_keeps_the_scene_it_was_made_in(planner):
    blocked = planner.with_scene(
        planner.scene.applied([SceneChange(Operation.ADD, "bump", shape=_bump())])
    )
    request = PlanRequest(start=planner.problem.start, goal=planner.problem.goal, seed=1)
    refused = blocked.plan(request)
    assert not refused.success and "bump" in refused.message
    assert planner.plan(request).success  # made before the change: its own scene


@pytest.mark.parametrize(
    "entry",
    [
        {"type": "box", "center": [0.1, 0.2, 0.3], "size": [0.3, 0.2, 0.1], "rpy": [0.3, -1.2, 2]},
        {"type": "sphere", "center": [0.1, 0.2, 0.3], "radius": 0.07},
        {"type": "ellipsoid", "center": [0, 0, 1], "radii": [0.3, 0.2, 0.1], "rpy": [1, 0.5, -2]},
        {"type": "capsule", "a": [0.1, 0.2, 0.3], "b": [-0.2, 0.4, 0.9], "radius": 0.05},
    ],
)
def test_shapes_make_the_same_shapes_through_scene_objects(entry):
    shape = Shape.from_dict({"name": "s", "role": "obstacle", **entry})
    again = change_from_msg(object_of_shape(shape, "world"), "world").shape
    assert again.kind == shape.kind and again.role == shape.role
    assert np.allclose(again.position, shape.position)
    if shape.kind == "capsule":
        assert np.allclose([again.a, again.b], [shape.a, shape.b])
    elif shape.kind != "sphere":
        assert np.allclose(again.rotation, shape.rotation)
        assert np.allclose(again.half_extents, shape.half_extents)


def test_matrix_rpy_inverts_rpy_matrix():
    generator = np.random.default_rng(7)
    for rpy in [*generator.uniform(-math.pi, math.pi, (200, 3)), [0.4, math.pi / 2, -1.0]]:
        rotation = rpy_matrix(rpy)
        assert np.allclose(rpy_matrix(matrix_rpy(rotation)), rotation, atol=1e-9)


def _problem_with(tmp_path, *extra) -> Path:
    """A problem file: seed_patient with `extra` obstacle entries beside its own."""
    entries = [o.shape.entry() for o in load_problem("seed_patient").obstacles]
    path = tmp_path / "meshed.yaml"
    path.write_text(yaml.safe_dump({"base": "seed_patient", "obstacles": [*entries, *extra]}))
    return path


def test_a_mesh_file_in_a_problem_binds_plans(tmp_path):
    """An STL beside the problem file (relative path, scale) where the goal's link 6 is: the goal
    is refused naming it; moved aside, plans pass it, each configuration of the path clear of it
    by coal's distance to the mesh."""
    lump = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    lump.export(tmp_path / "lump.stl")
    entry = {"name": "lump", "type": "mesh", "path": "lump.stl", "scale": [0.05, 0.04, 0.04]}
    path = _problem_with(tmp_path, {**entry, "center": BUMP["position"]})
    planner = RcmPlanner(problem=load_problem(path))
    lump_shape = planner.problem.obstacles[-1].shape
    assert lump_shape.kind == "mesh" and len(lump_shape.triangles) == len(lump.faces)
    request = PlanRequest(start=planner.problem.start, goal=planner.problem.goal, seed=2)
    refused = planner.plan(request)
    assert not refused.success and "lump / iiwa_link_6_0" in refused.message
    aside = load_problem(_problem_with(tmp_path, {**entry, "center": [0.385, 0.381, 1.0]}))
    planned = RcmPlanner(problem=aside).plan(request)
    assert planned.success, planned.message
    reference = ValidityChecker(
        planner.robot, aside.constraint, replace(aside.checks, needle="on_axis"), aside.obstacles
    )
    for q in planned.trajectory.positions:
        assert reference.check(q).get("obstacles").value > 0.0


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"path": "none.stl"}, "no mesh file"),
        ({"path": "lump.stl", "vertices": [[0, 0, 0]]}, "needs path (and scale) or vertices"),
        ({"path": "lump.stl", "scale": [1, -1, 1]}, "scale must be a positive number or three"),
        ({"vertices": [[0, 0, 0]] * 3, "triangles": [[0, 1, 3]]}, "index vertices it does not"),
        ({"vertices": [[0, 0, 0]] * 3, "triangles": []}, "it has no triangles"),
        ({"path": "bad.stl"}, "holds no triangles"),
    ],
)
def test_bad_meshes_are_refused_naming_the_field(tmp_path, fields, message):
    trimesh.creation.box().export(tmp_path / "lump.stl")
    (tmp_path / "bad.stl").write_text("not a mesh")
    entry = {"name": "lump", "type": "mesh", "center": [0, 0, 2], **fields}
    with pytest.raises(ProblemError, match=re.escape(message)):
        load_problem(_problem_with(tmp_path, entry))


def test_the_winding_number_tells_inside_from_outside():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.1)
    entry = {"name": "s", "type": "mesh", "center": [0.2, 0.0, 0.5], "rpy": [0.3, 0.2, 0.1]}
    shape = Shape.from_dict({**entry, "vertices": sphere.vertices, "triangles": sphere.faces})
    rng = np.random.default_rng(3)
    points = shape.center + rng.uniform(-0.15, 0.15, (300, 3))
    distance = np.linalg.norm(points - shape.center, axis=1)
    clear = np.abs(distance - 0.1) > 0.002  # the facets lie within 1.3 mm inside the sphere
    inside = [shape.contains(p) for p in points[clear]]
    assert inside == list(distance[clear] < 0.1)

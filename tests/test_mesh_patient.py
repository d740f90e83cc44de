"""The patient body as a mesh (seed_patient_mesh: the shipped torso.stl): the file is what
torso.py makes, a closed mesh wound outward; insertion, an RCM motion and retraction plan on it;
and along every planned trajectory the tip is inside the mesh only with the needle through the
port, judged by this test's own inside test (ray parity), not the kernel's (pseudo-normals) nor
the reference's (winding numbers). A mesh that is not closed is refused as a patient body."""

import mujoco
import numpy as np
import pytest
import trimesh
from builtin_interfaces.msg import Time
from foxglove.messages import SceneUpdate
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from visualization_msgs.msg import Marker, MarkerArray

import rcm_kernel
from iiwa_needle_description import SceneError, Shape, load_scene, mjcf
from iiwa_needle_description.torso import FILE, torso_mesh
from rcm_planner.core import PlanRequest, RcmPlanner, load_problem
from rcm_planner.core.insertion import InsertionPlanner, InsertionRequest
from rcm_planner.core.port_map import PortMap
from rcm_planner.live.scene import scene_update
from rcm_planner.ros.markers import scene_marker

PROBLEM = load_problem("seed_patient_mesh")
RAY = np.array([0.31, 0.17, 0.93]) / np.linalg.norm([0.31, 0.17, 0.93])  # off every axis


@pytest.fixture(scope="module")
def planner():
    return RcmPlanner(problem=PROBLEM)


@pytest.fixture(scope="module")
def corners():
    """The torso's triangles in the base frame, read from the file by trimesh directly."""
    torso = next(o for o in PROBLEM.obstacles if o.is_patient)
    mesh = trimesh.load_mesh(FILE)
    return (np.asarray(mesh.vertices) + torso.shape.center)[np.asarray(mesh.faces)]


def _crossings(corners, origin, direction, longest: float) -> np.ndarray:
    """Parameters t in [0, longest] where origin + t direction crosses a triangle."""
    p0, e1, e2 = corners[:, 0], corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    h = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, h)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = origin - p0
        u = np.einsum("ij,ij->i", s, h) / det
        q = np.cross(s, e1)
        v = (q @ direction) / det
        t = np.einsum("ij,ij->i", e2, q) / det
    hit = (np.abs(det) > 1e-15) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= longest)
    return np.sort(t[hit])


def _inside(corners, point) -> bool:
    return len(_crossings(corners, point, RAY, np.inf)) % 2 == 1


def _assert_only_through_the_port(planner, corners, positions, what: str) -> int:
    """Every configuration with the tip inside enters the mesh within the tolerance of the
    port, its tool base outside; how many had the tip inside."""
    data, port = planner.robot.create_data(), PROBLEM.constraint
    inside = 0
    for i, q in enumerate(positions):
        base, tip = data.tool(q)
        if not _inside(corners, tip):
            continue
        inside += 1
        assert not _inside(corners, base), f"{what} {i}: the tool base is in the body"
        entry = base + _crossings(corners, base, tip - base, 1.0)[0] * (tip - base)
        off = float(np.linalg.norm(entry - port.point))
        assert off <= port.tolerance + 1e-6, f"{what} {i}: enters {off * 1e3:.2f} mm off the port"
    return inside


def test_the_shipped_torso_is_the_generated_closed_mesh():
    shipped, made = trimesh.load_mesh(FILE), torso_mesh()
    assert len(shipped.faces) == len(made.faces) == 5120
    assert shipped.is_watertight and shipped.is_winding_consistent and shipped.volume > 0
    assert np.isclose(shipped.volume, made.volume, rtol=1e-6)  # the file stores float32
    torso = next(o for o in PROBLEM.obstacles if o.is_patient)
    assert torso.kind == "mesh" and torso.name == "torso"


def test_insertion_motion_and_retraction_enter_only_through_the_port(planner, corners):
    insertion = InsertionPlanner(planner)
    inserted = insertion.plan(InsertionRequest(start=PROBLEM.home, seed=1))
    assert inserted.success, inserted.message
    assert inserted.phase_names == ["approach", "insertion"]
    end = inserted.trajectory.positions[-1]
    deep = _assert_only_through_the_port(planner, corners, inserted.trajectory.positions, "in")
    assert deep > 0 and _inside(corners, planner.robot.create_data().tool(end)[1])
    moved = planner.plan(PlanRequest(start=PROBLEM.start, goal=PROBLEM.goal, seed=1))
    assert moved.success, moved.message
    assert _assert_only_through_the_port(planner, corners, moved.trajectory.positions, "rcm") > 0
    retracted = insertion.plan(
        InsertionRequest(start=end, retract=True, goal=PROBLEM.home, seed=1)
    )
    assert retracted.success, retracted.message
    _assert_only_through_the_port(planner, corners, retracted.trajectory.positions, "out")
    last = planner.robot.create_data().tool(retracted.trajectory.positions[-1])[1]
    assert not _inside(corners, last)


def test_an_open_mesh_is_refused_as_a_patient_body():
    sphere = trimesh.creation.icosphere(subdivisions=1, radius=0.1)
    entry = {"name": "organ", "type": "mesh", "role": "patient", "center": [0, 0, 1]}
    with pytest.raises(SceneError, match="is not watertight"):
        Shape.from_dict({**entry, "vertices": sphere.vertices, "triangles": sphere.faces[1:]})
    inverted = sphere.faces[:, ::-1]
    with pytest.raises(SceneError, match="encloses no positive volume"):
        Shape.from_dict({**entry, "vertices": sphere.vertices, "triangles": inverted})


def test_the_port_map_runs_on_the_mesh(planner):
    """Surface points from rays out of the torso's centre, on the mesh, their normals its
    triangles'; the problem's port among the insertable ones."""
    result = PortMap(planner).build(0.08)
    torso = planner.patient
    assert len(result.points) > 20 and 0 < result.insertable < len(result.points)
    assert np.allclose(torso.depth_values(result.points), 1.0, atol=1e-9)
    nearest = int(np.argmin(np.linalg.norm(result.points - PROBLEM.constraint.point, axis=1)))
    assert result.verdicts[nearest].insertable


def test_the_simulator_draws_the_mesh_torso():
    """MuJoCo gets the torso as a mesh geom of its triangles, without contacts."""
    spec = mjcf.build_spec("iiwa7_needle")
    mjcf.add_shapes(spec, load_scene("seed_patient_mesh"))
    model = spec.compile()
    geom = model.geom("scene_torso")
    assert geom.type[0] == mujoco.mjtGeom.mjGEOM_MESH and geom.contype[0] == 0
    assert model.nmesh == 1 and model.mesh_facenum[0] == 5120


def test_the_markers_and_the_live_view_show_the_mesh():
    """The torso's marker is a triangle list of its corners in its own frame at its pose, and
    the live view's SceneUpdate carries them as a TriangleListPrimitive."""
    torso = next(o for o in PROBLEM.obstacles if o.is_patient).shape
    marker = scene_marker(100, torso, Time())
    assert marker.type == Marker.TRIANGLE_LIST and len(marker.points) == 3 * 5120
    assert marker.pose.position.x == pytest.approx(torso.center[0]) and marker.text == "torso"
    schema = SceneUpdate.get_schema()  # decoded as a Foxglove client does, by its schema
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(file)
    decoded = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    update = decoded.FromString(scene_update(MarkerArray(markers=[marker])).encode())
    (entity,) = update.entities
    assert len(entity.triangles) == 1 and len(entity.triangles[0].points) == 3 * 5120


def test_the_mesh_benchmark_names_its_queries():
    mesh = trimesh.load_mesh(FILE)
    timed = rcm_kernel.time_mesh(mesh.vertices, mesh.faces.astype(float), 200)
    names = {"exact", "bounded", "signed_distance", "signed_distance_bound", "first_crossing"}
    assert set(timed) == names
    assert all(v > 0.0 for v in timed.values())  # ns per call; the figures are not asserted

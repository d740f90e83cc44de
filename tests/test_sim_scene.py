"""The scene (table, patient, obstacles) in the simulator and the pictures: geoms in the MuJoCo
model, sim_node's problem parameter (and its errors), and the bring-up passing the planner's
problem."""

import math
import os
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
import pytest
from sim_helpers import NAMES, Q_SEED, SIM_NODE, Sim

from iiwa_needle_description import load_scene, mjcf, parse_shapes, problem_path
from iiwa_needle_description.render import scene_model
from rcm_planner.bringup import problem_file, standard_nodes
from rcm_planner.core import PlannerSettings

ROOT = Path(__file__).resolve().parents[1]
SEED_PATIENT = problem_path("seed_patient")


def compiled(shapes):
    spec = mjcf.build_spec()
    mjcf.add_shapes(spec, shapes)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    return model, data


# --- the model
# ---------------------------------------------------------------------------------------


def test_seed_patient_table_and_torso_are_static_geoms_without_contacts():
    model, data = compiled(load_scene(SEED_PATIENT))
    table, torso = model.geom("scene_table"), model.geom("scene_torso")
    assert (
        table.type[0] == mujoco.mjtGeom.mjGEOM_BOX
        and torso.type[0] == mujoco.mjtGeom.mjGEOM_ELLIPSOID
    )
    np.testing.assert_allclose(data.geom("scene_table").xpos, [0.85, 0.75, 0.096459])
    np.testing.assert_allclose(table.size, [0.30, 0.95, 0.096459])  # half edge lengths
    np.testing.assert_allclose(data.geom("scene_torso").xpos, [0.827104, 0.733661, 0.392918])
    np.testing.assert_allclose(torso.size, [0.25, 0.35, 0.20])  # semi-axes
    for geom in (table, torso):
        assert geom.bodyid[0] == 0 and geom.contype[0] == 0 and geom.conaffinity[0] == 0
    assert torso.rgba[3] < 1.0 and table.rgba[3] == 1.0  # the patient translucent
    # The robot is untouched: same joints, actuators and sites as the simulator without a scene.
    plain = mjcf.build_model()
    assert (model.nq, model.nu, model.nsite, model.ngeom) == (
        plain.nq,
        plain.nu,
        plain.nsite,
        plain.ngeom + 2,
    )


def test_rotated_shapes_have_the_pose_of_scene_shape():
    shapes = parse_shapes(
        [
            {
                "name": "box",
                "type": "box",
                "center": [0.5, -0.2, 0.3],
                "size": [0.2, 0.1, 0.4],
                "rpy": [0.3, -0.2, 0.7],
            },
            {
                "name": "body",
                "type": "ellipsoid",
                "center": [0.6, 0.4, 0.2],
                "radii": [0.3, 0.2, 0.1],
                "rpy": [0.5, 0.1, -1.2],
            },
            {
                "name": "turned",
                "type": "box",
                "center": [0.0, 0.5, 0.1],
                "size": [0.4, 0.1, 0.1],
                "rpy": [0.0, 0.0, math.pi / 2],
            },
            {
                "name": "rod",
                "type": "capsule",
                "a": [0.2, 0.1, 0.0],
                "b": [0.4, 0.3, 0.5],
                "radius": 0.03,
            },
            {"name": "ball", "type": "sphere", "center": [-0.3, 0.0, 0.6], "radius": 0.05},
        ]
    )
    model, data = compiled(shapes)
    for shape in shapes:
        geom = data.geom(f"scene_{shape.name}")
        np.testing.assert_allclose(geom.xpos, shape.position, atol=1e-12, err_msg=shape.name)
        np.testing.assert_allclose(
            geom.xmat.reshape(3, 3), shape.rotation, atol=1e-9, err_msg=shape.name
        )
    # Independently of Shape.rotation: yaw 90 deg turns the box's long x edge onto y.
    np.testing.assert_allclose(
        data.geom("scene_turned").xmat.reshape(3, 3)[:, 0], [0, 1, 0], atol=1e-12
    )
    rod = shapes[3]
    axis = data.geom("scene_rod").xmat.reshape(3, 3)[:, 2]
    np.testing.assert_allclose(axis, (rod.b - rod.a) / np.linalg.norm(rod.b - rod.a), atol=1e-9)
    np.testing.assert_allclose(
        model.geom("scene_rod").size[:2], [0.03, np.linalg.norm(rod.b - rod.a) / 2]
    )
    assert model.geom("scene_ball").size[0] == 0.05


def test_pictures_show_the_scene_only_when_given():
    shapes = load_scene(SEED_PATIENT)

    def names(model):
        return {model.geom(i).name for i in range(model.ngeom)}

    # The table is drawn as a top on four legs at its height (planned with as a box to the floor).
    drawn = names(scene_model(shapes))
    assert {"scene_table_top", "scene_torso"} <= drawn and "scene_table" not in drawn
    assert {f"scene_table_leg_{i}" for i in range(1, 5)} <= drawn
    assert not any(name.startswith("scene_") for name in names(scene_model()))
    # Rendered in a process of its own: MUJOCO_GL counts only before mujoco's import, which this
    # process has long done (without a display, the default backend cannot render).
    script = f"""
import numpy as np
from iiwa_needle_description import load_scene
from iiwa_needle_description.render import render_frames
without, with_scene = (render_frames([{Q_SEED.tolist()}], size=(64, 64), shapes=s)[0]
                       for s in ((), load_scene({str(SEED_PATIENT)!r})))
assert with_scene.shape == without.shape == (64, 64, 3)
print(np.any(with_scene != without, axis=2).mean())
"""
    run = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "MUJOCO_GL": "egl"},
    )
    assert run.returncode == 0, run.stderr
    assert float(run.stdout.split()[-1]) > 0.05  # share of pixels the table and torso change


# --- sim_node
# ------------------------------------------------------------------------------------------


def test_sim_node_draws_the_scene_and_runs_as_usual(processes, ros_node):
    sim = Sim(processes, ros_node, "-p", "problem:=seed_patient", real_time_factor=0.0)
    sim.wait_for(lambda: len(sim.states) > 20, 10.0, "20 joint states")
    assert all(list(m.name) == NAMES for m in sim.states)
    np.testing.assert_allclose(sim.position(), Q_SEED, atol=1e-6)
    assert "scene: table, torso from seed_patient" in processes.log(sim.process)


@pytest.mark.parametrize(
    "text, expected",
    [
        (None, "not found"),
        ("obstacles:\n  - {name: ball, type: sphere, center: [0.5, 0.0, 0.3]}\n", "ball.radius"),
        ("obstacles: [\n  - {name: \n", "line 2"),  # the parser's message spans several lines
    ],
    ids=["missing", "no radius", "bad yaml"],
)
def test_a_bad_problem_stops_the_node_with_a_one_line_error(processes, tmp_path, text, expected):
    path = tmp_path / "scene.yaml"
    if text is not None:
        path.write_text(text)
    process = processes.start("sim_node", [str(SIM_NODE), "--ros-args", "-p", f"problem:={path}"])
    try:
        code = process.wait(timeout=30.0)
    except subprocess.TimeoutExpired:
        pytest.fail(f"sim_node still runs with {path}:\n{processes.log(process)}")
    log = processes.log(process)
    assert code == 1, log
    assert "Traceback" not in log, log
    errors = [line for line in log.splitlines() if "cannot start" in line]
    assert len(errors) == 1, log
    assert "problem" in errors[0] and str(path) in errors[0] and expected in errors[0], log
    assert "simulating" not in log


# --- bring-up
# ------------------------------------------------------------------------------------------


def test_bringup_gives_the_sim_the_planners_problem_unless_told_otherwise():
    sim_command = standard_nodes(record=False)[0][1]
    assert f"problem:={problem_file()}" in sim_command
    assert problem_file().stem == PlannerSettings.load().problem
    own = standard_nodes(record=False, sim_params={"problem": "/elsewhere/scene.yaml"})[0][1]
    assert own.count("-p") == 2 and "problem:=/elsewhere/scene.yaml" in own
    assert 'problem:=""' in standard_nodes(record=False, sim_params={"problem": ""})[0][1]


def test_bringup_scene_argument_is_what_the_sim_reads(processes):
    """The bring-up's -p arguments, as they are, start a sim with the planner's scene."""
    command = [str(c) for c in standard_nodes(real_time_factor=0.0, record=False)[0][1]]
    process = processes.start("bringup_sim", command)
    deadline = time.monotonic() + 30.0
    while "simulating" not in processes.log(process):
        assert process.poll() is None and time.monotonic() < deadline, processes.log(process)
        time.sleep(0.1)
    assert f"scene: table, torso from {problem_file()}" in processes.log(process)


def test_bringup_home_starts_the_sim_with_the_needle_outside():
    from rcm_planner.bringup import home_params
    from rcm_planner.core import load_problem

    home = load_problem(problem_file()).home
    sim_command = dict(standard_nodes(record=False, sim_params=home_params()))["sim"]
    assert "initial_positions:=[" + ",".join(str(v) for v in home.tolist()) + "]" in sim_command

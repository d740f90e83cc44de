"""The MuJoCo model of the iiwa + needle, generated from the one URDF (urdf/iiwa7_needle.urdf).

Kinematics, limits and inertias come from the URDF unchanged; this module adds only what MuJoCo
needs on top: capsules for the URDF's capsule-cylinders, sites on the tool, gravity compensation,
joint-position actuators and the physics time step.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

from .description import JOINT_NAMES, urdf_path

TOOL_BASE_SITE = "tool_base"
TIP_SITE = "needle_tip"

# Position-servo stiffness [Nm/rad] per joint, and joint damping / reflected rotor inertia: the
# iiwa's harmonic drives make the armature large, which is what keeps a stiff servo stable at 1
# kHz. With velocity fed forward (sim_node) the tracking error is about inertia * acceleration /
# kp: these gains keep it at 1-2 mrad at the planner's 2 rad/s^2; stiffer servos overshoot more
# after large set-point steps, which saturate the URDF torque limits.
DEFAULT_KP = (6000.0, 6000.0, 3000.0, 3000.0, 1600.0, 600.0, 600.0)
ARMATURE = (0.4, 0.4, 0.3, 0.3, 0.2, 0.1, 0.1)
DAMPING = (1.0, 1.0, 0.8, 0.8, 0.5, 0.2, 0.2)
# Upper bounds of the inertia [kg m^2] each servo drives (this model's mass-matrix diagonal,
# armature included, over the joint ranges; tests/test_sim_node.py checks them). kv damps that
# inertia critically, so no posture rings; lighter postures are overdamped, which only slows
# settling.
MAX_INERTIA = (4.3, 4.3, 1.1, 1.1, 0.23, 0.13, 0.11)


def build_spec(
    path: str | os.PathLike | None = None,
    timestep: float = 0.001,
    kp: tuple[float, ...] = DEFAULT_KP,
) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(path or urdf_path()))
    spec.compiler.fusestatic = False  # keep the flange and needle_tip frames as bodies
    spec.compiler.discardvisual = False  # geoms without contacts (below) are still drawn
    spec.option.timestep = timestep
    # Integrates the servos' velocity gain implicitly: stable for the stiff, heavily damped servo
    # at every inertia.
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    for geom in spec.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        # Planned motions are collision-checked; the simulator only tracks them.
        geom.contype = 0
        geom.conaffinity = 0
    for body in spec.bodies:
        body.gravcomp = 1.0
    spec.body("iiwa_link_ee").add_site(name=TOOL_BASE_SITE)
    spec.body("needle_tip").add_site(name=TIP_SITE)
    for index, name in enumerate(JOINT_NAMES):
        joint = spec.joint(name)
        joint.armature = ARMATURE[index]
        joint.damping = [DAMPING[index], 0.0, 0.0]  # linear term only
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_position(kp=kp[index], kv=2.0 * np.sqrt(kp[index] * MAX_INERTIA[index]))
        actuator.ctrlrange = joint.range
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    return spec


def build_model(path: str | os.PathLike | None = None, timestep: float = 0.001) -> mujoco.MjModel:
    return build_spec(path, timestep).compile()


def joint_addresses(model: mujoco.MjModel) -> np.ndarray:
    """qpos indices of iiwa_joint_1..7."""
    return np.array([model.jnt_qposadr[model.joint(name).id] for name in JOINT_NAMES])


def site_positions(
    model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Tool base and needle tip positions [m] at q, by MuJoCo's own forward kinematics."""
    data.qpos[joint_addresses(model)] = q
    mujoco.mj_kinematics(model, data)
    return data.site(TOOL_BASE_SITE).xpos.copy(), data.site(TIP_SITE).xpos.copy()


def add_shapes(spec: mujoco.MjSpec, shapes) -> None:
    """Draw scene shapes (scene.Shape) in a model as static geoms without contacts: the simulator
    only tracks planned motions, the planner keeps them collision-free."""
    types = {
        "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
        "ellipsoid": mujoco.mjtGeom.mjGEOM_ELLIPSOID,
    }
    for shape in shapes:
        if shape.kind == "capsule":
            size = [shape.radius, float(np.linalg.norm(shape.b - shape.a)) / 2, 0.0]
        else:
            size = shape.half_extents.tolist()
        quaternion = np.zeros(4)
        mujoco.mju_mat2Quat(quaternion, shape.rotation.flatten())
        spec.worldbody.add_geom(
            name=f"scene_{shape.name}",
            type=types[shape.kind],
            size=size,
            pos=shape.position.tolist(),
            quat=quaternion.tolist(),
            rgba=list(shape.rgba),
            contype=0,
            conaffinity=0,
        )

"""Offscreen pictures of the iiwa with MuJoCo's renderer (headless: set MUJOCO_GL=egl).

`shapes` (scene.Shape: table, patient, ...) are drawn as in the simulator."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402  (MUJOCO_GL must be set before the import)

from . import mjcf  # noqa: E402

LINK_RGBA = (0.85, 0.45, 0.1, 1.0)  # KUKA orange
TOOL_RGBA = (0.75, 0.75, 0.8, 1.0)
# Default camera: frames the robot and seed_patient's torso side by side.
LOOKAT = (0.55, 0.4, 0.35)
DISTANCE = 2.2


def scene_model(shapes=()) -> mujoco.MjModel:
    """The simulator's model with `shapes`, plus what only pictures need: a floor, lights and
    colours."""
    spec = mjcf.build_spec()
    for geom in spec.geoms:
        geom.rgba = TOOL_RGBA if geom.name.startswith("needle") else LINK_RGBA
    mjcf.add_shapes(spec, shapes)  # after the robot's colours: the shapes keep their own
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[2.0, 2.0, 0.01],
        rgba=[0.35, 0.37, 0.4, 1.0],
        contype=0,
        conaffinity=0,
    )
    spec.worldbody.add_light(pos=[0.5, -0.5, 3.0], dir=[0.0, 0.2, -1.0], diffuse=[0.8, 0.8, 0.8])
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    return spec.compile()


def _add_sphere(scene: mujoco.MjvScene, centre, radius: float, rgba) -> None:
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_SPHERE,
        np.full(3, radius),
        np.asarray(centre, dtype=float),
        np.eye(3).flatten(),
        np.asarray(rgba, dtype=np.float32),
    )
    scene.ngeom += 1


def render_frames(
    configurations: np.ndarray,
    spheres=(),
    trace=(),
    size=(360, 360),
    lookat=None,
    distance: float = DISTANCE,
    azimuth: float = -60.0,
    elevation: float = -15.0,
    shapes=(),
) -> list[np.ndarray]:
    """One RGB image per configuration. Drawn in every frame: `spheres` = [(centre, radius, rgba)]
    (RCM point, safety sphere, ...), `trace`, points of the needle-tip path, as small dots, and the
    scene `shapes`."""
    model = scene_model(shapes)
    data = mujoco.MjData(model)
    addresses = mjcf.joint_addresses(model)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = lookat if lookat is not None else LOOKAT
    camera.distance, camera.azimuth, camera.elevation = distance, azimuth, elevation
    frames = []
    with mujoco.Renderer(model, size[0], size[1]) as renderer:
        for q in configurations:
            data.qpos[addresses] = q
            mujoco.mj_kinematics(model, data)
            renderer.update_scene(data, camera)
            for centre, radius, rgba in spheres:
                _add_sphere(renderer.scene, centre, radius, rgba)
            for tip in trace:
                _add_sphere(renderer.scene, tip, 0.003, (1.0, 1.0, 1.0, 1.0))
            frames.append(renderer.render().copy())
    return frames


def tip_positions(configurations: np.ndarray) -> np.ndarray:
    """Needle-tip positions [m] by MuJoCo's forward kinematics."""
    model = mjcf.build_model()
    data = mujoco.MjData(model)
    return np.array([mjcf.site_positions(model, data, q)[1] for q in configurations])


def render_strip(
    configurations: np.ndarray,
    path: str | Path,
    spheres=(),
    frames: int = 5,
    size=(360, 360),
    shapes=(),
) -> Path:
    """A horizontal strip of `frames` evenly spaced moments of the motion, saved as PNG."""
    from PIL import Image

    configurations = np.asarray(configurations, dtype=float)
    chosen = configurations[
        np.linspace(0, len(configurations) - 1, min(frames, len(configurations))).astype(int)
    ]
    trace = tip_positions(configurations[:: max(1, len(configurations) // 60)])
    images = render_frames(chosen, spheres, trace, size, shapes=shapes)
    strip = np.concatenate(images, axis=1)
    path = Path(path)
    Image.fromarray(strip).save(path)
    return path

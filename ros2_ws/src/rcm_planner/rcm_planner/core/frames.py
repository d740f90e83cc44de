"""The robot's link frames as a transform tree (what /tf and /tf_static carry), from the one model.

Every link of the URDF is a frame named like its link; each edge of the tree is the link's joint,
parent link -> child link, as robot_state_publisher publishes them. Links fixed to the root
(world -> iiwa_link_0) never move: they are static. The others, the flange and the needle tip
included, change with the joint positions and are evaluated per configuration.

The port frame (PORT_FRAME) sits at the RCM point with its z axis along the outward normal of the
body wall, so that a tool pointing into the patient points along its -z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .robot import RobotData, RobotModel

PORT_FRAME = "rcm_port"


@dataclass(frozen=True)
class FrameTransform:
    """Pose of `child` in `parent`: translation [m] and unit quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation: np.ndarray
    rotation: np.ndarray

    @classmethod
    def from_se3(cls, parent: str, child: str, placement: pin.SE3) -> FrameTransform:
        quaternion = pin.Quaternion(placement.rotation)
        return cls(
            parent,
            child,
            placement.translation.copy(),
            np.array([quaternion.x, quaternion.y, quaternion.z, quaternion.w]),
        )

    def matrix(self) -> np.ndarray:
        """4x4 homogeneous transform taking child coordinates to parent coordinates."""
        x, y, z, w = self.rotation
        result = np.eye(4)
        result[:3, :3] = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
        result[:3, 3] = self.translation
        return result


class FrameTree:
    """The link tree of a RobotModel: static edges once, moving edges per configuration."""

    def __init__(self, robot: RobotModel):
        self.robot = robot
        model = robot.model
        links = [i for i, frame in enumerate(model.frames) if frame.type == pin.FrameType.BODY]
        self.root = model.frames[links[0]].name if links else ""
        # (parent link frame id, child link frame id, whether the child moves with a joint)
        self._edges: list[tuple[int, int, bool]] = []
        for child in links:
            joint_frame = model.frames[model.frames[child].parentFrame]
            parent = joint_frame.parentFrame
            if parent == child or model.frames[parent].type != pin.FrameType.BODY:
                continue  # the root link
            moving = model.frames[child].parentJoint != 0
            self._edges.append((parent, child, moving))
        self.frames = tuple(model.frames[i].name for i in links)

    def parent_of(self) -> dict[str, str]:
        names = self.robot.model.frames
        return {names[child].name: names[parent].name for parent, child, _ in self._edges}

    def static(self) -> list[FrameTransform]:
        """Edges that no joint moves (the base in the world)."""
        data = self.robot.model.createData()
        pin.framesForwardKinematics(self.robot.model, data, np.zeros(self.robot.nq))
        return [self._edge(data, p, c) for p, c, moving in self._edges if not moving]

    def moving(self, data: RobotData, q: np.ndarray) -> list[FrameTransform]:
        """Every edge below a joint (links 1..7, flange, needle, needle tip) at configuration q."""
        pin.framesForwardKinematics(self.robot.model, data.data, np.asarray(q, dtype=float))
        return [self._edge(data.data, p, c) for p, c, moving in self._edges if moving]

    def _edge(self, data, parent: int, child: int) -> FrameTransform:
        frames = self.robot.model.frames
        relative = data.oMf[parent].actInv(data.oMf[child])
        return FrameTransform.from_se3(frames[parent].name, frames[child].name, relative)


def port_transform(point, outward_normal, parent: str = "world") -> FrameTransform:
    """The port frame: origin at the RCM point, z along the outward normal (z of the parent when
    the constraint has no normal), x and y completing a right-handed frame."""
    normal = np.asarray(outward_normal, dtype=float)
    length = float(np.linalg.norm(normal))
    z = normal / length if length > 0.0 else np.array([0.0, 0.0, 1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    rotation = np.column_stack([x, np.cross(z, x), z])
    return FrameTransform.from_se3(
        parent, PORT_FRAME, pin.SE3(rotation, np.asarray(point, dtype=float))
    )


def compose(transforms: dict[str, FrameTransform], target: str, root: str) -> np.ndarray:
    """Pose (4x4) of frame `target` in `root`, chaining child -> parent transforms keyed by child;
    raises KeyError naming the first frame without a parent on the way."""
    result = np.eye(4)
    frame = target
    for _ in range(len(transforms) + 1):  # a longer chain has a cycle
        if frame == root:
            return result
        if frame not in transforms:
            raise KeyError(frame)
        edge = transforms[frame]
        result = edge.matrix() @ result
        frame = edge.parent
    raise KeyError(f"{target}: its parents form a cycle")

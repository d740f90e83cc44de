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

from iiwa_needle_description.scene import z_onto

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
            if model.frames[parent].type != pin.FrameType.BODY:
                continue  # the root link, below which is only the universe
            moving = model.frames[child].parentJoint != 0
            self._edges.append((parent, child, moving))
        self.frames = tuple(model.frames[i].name for i in links)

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
    the constraint has no normal)."""
    rotation = z_onto(np.asarray(outward_normal, dtype=float))
    return FrameTransform.from_se3(
        parent, PORT_FRAME, pin.SE3(rotation, np.asarray(point, dtype=float))
    )

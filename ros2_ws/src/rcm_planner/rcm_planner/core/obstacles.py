"""Environment obstacles (spheres, boxes, capsules) fixed in the robot base frame."""
from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin


class ObstacleError(ValueError):
    """An obstacle description is malformed; the message names the field."""


@dataclass(frozen=True)
class Obstacle:
    """kind: sphere (center, radius) | box (center, size = full edge lengths, rpy) |
    capsule (a, b, radius). All in metres / radians, base frame."""
    name: str
    kind: str
    center: np.ndarray = None
    radius: float = 0.0
    size: np.ndarray = None
    rpy: np.ndarray = None
    a: np.ndarray = None
    b: np.ndarray = None

    @classmethod
    def from_dict(cls, values: dict, index: int = 0) -> "Obstacle":
        kind = values.get("type")
        name = values.get("name", f"obstacle_{index}")

        def vec(key):
            if key not in values:
                raise ObstacleError(f"{name}: {kind} needs '{key}'")
            array = np.asarray(values[key], dtype=float).reshape(-1)
            if array.shape != (3,) or not np.all(np.isfinite(array)):
                raise ObstacleError(f"{name}.{key} must be 3 finite numbers, got {values[key]}")
            return array

        def positive(key):
            value = float(values.get(key, 0.0))
            if not value > 0.0:
                raise ObstacleError(f"{name}.{key} must be positive, got {value}")
            return value

        if kind == "sphere":
            return cls(name, kind, center=vec("center"), radius=positive("radius"))
        if kind == "box":
            size = vec("size")
            if np.any(size <= 0):
                raise ObstacleError(f"{name}.size must be positive, got {size.tolist()}")
            rpy = vec("rpy") if "rpy" in values else np.zeros(3)
            return cls(name, kind, center=vec("center"), size=size, rpy=rpy)
        if kind == "capsule":
            return cls(name, kind, a=vec("a"), b=vec("b"), radius=positive("radius"))
        raise ObstacleError(f"{name}: type must be sphere, box or capsule, got {kind!r}")

    def geometry(self) -> tuple[coal.CollisionGeometry, pin.SE3]:
        """The coal shape and its pose in the base frame."""
        if self.kind == "sphere":
            return coal.Sphere(self.radius), pin.SE3(np.eye(3), self.center)
        if self.kind == "box":
            return coal.Box(*self.size), pin.SE3(pin.rpy.rpyToMatrix(self.rpy), self.center)
        along = self.b - self.a
        length = float(np.linalg.norm(along))
        rotation = np.eye(3)
        if length > 0.0:
            # Any rotation taking z onto the capsule axis.
            rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), along / length).matrix()
        return coal.Capsule(self.radius, length), pin.SE3(rotation, (self.a + self.b) / 2)

"""Environment obstacles and the patient body, fixed in the robot base frame.

The shapes and their file format belong to the description (iiwa_needle_description.scene: the
simulator draws the same problem file); an Obstacle holds one and adds what planning needs: coal
collision geometry and, for the patient body, the closed-form quantities of the port checks (is a
point inside, where does a line enter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import coal
import numpy as np
import pinocchio as pin

from iiwa_needle_description import SceneError as ObstacleError
from iiwa_needle_description import Shape, parse_shapes

from .mesh_body import MeshBody

__all__ = ["Obstacle", "ObstacleError", "parse_obstacles", "patient_body", "port_violation"]


@dataclass(frozen=True)
class Obstacle:
    """A scene shape (iiwa_needle_description.Shape: its fields, frame and units) as planning sees
    it."""

    shape: Shape

    @classmethod
    def from_dict(cls, values: dict, index: int = 0) -> Obstacle:
        """From one entry of a problem's `obstacles` list (raises ObstacleError)."""
        return cls(Shape.from_dict(values, index))

    @property
    def name(self) -> str:
        return self.shape.name

    @property
    def kind(self) -> str:
        return self.shape.kind

    @property
    def is_patient(self) -> bool:
        return self.shape.role == "patient"

    def geometry(self) -> tuple[coal.CollisionGeometry, pin.SE3]:
        """The coal shape and its pose in the base frame."""
        shape = self.shape
        pose = pin.SE3(shape.rotation, shape.position)
        if shape.kind == "sphere":
            return coal.Sphere(shape.radius), pose
        if shape.kind == "box":
            return coal.Box(*shape.size), pose
        if shape.kind == "ellipsoid":
            return coal.Ellipsoid(*shape.radii), pose
        if shape.kind == "mesh":
            return self._bvh, pose
        return coal.Capsule(shape.radius, float(np.linalg.norm(shape.b - shape.a))), pose

    @cached_property
    def _bvh(self) -> coal.BVHModelOBBRSS:
        """A mesh's bounding volume tree (coal's OBB-RSS), built once."""
        vertices, triangles = self.shape.vertices, self.shape.triangles
        model = coal.BVHModelOBBRSS()
        model.beginModel(len(triangles), len(vertices))
        model.addVertices(np.ascontiguousarray(vertices, dtype=float))
        model.addTriangles(np.ascontiguousarray(triangles, dtype=np.int64))
        model.endModel()
        return model

    # -- the patient body (convex: sphere, ellipsoid, box) ------------------------------------
    @cached_property
    def _to_local(self) -> np.ndarray:
        # Runs in every port check: rotation and scaling folded into one matrix, once.
        return self.shape.rotation.T / self.shape.half_extents[:, None]

    def _local(self, x: np.ndarray) -> np.ndarray:
        """x in the body's frame, scaled so that the surface is the unit sphere (or cube)."""
        return self._to_local @ (x - self.shape.center)

    @cached_property
    def mesh_body(self) -> MeshBody | None:
        """A mesh's distance, inside test and crossings (mesh_body.py); None for the others."""
        return MeshBody(self.shape) if self.kind == "mesh" else None

    def depth_value(self, x) -> float:
        """The body's gauge at x: < 1 inside, 1 on the surface, > 1 outside (a mesh: 1 plus the
        signed distance [m]). Changes by at most `depth_rate` per metre that x moves."""
        if self.mesh_body is not None:
            return 1.0 + self.mesh_body.signed_distance(x)
        local = self._local(x)
        return float(np.max(np.abs(local)) if self.kind == "box" else math.sqrt(local @ local))

    def surface_offset(self, x) -> float:
        """How far x is off the surface [m], roughly for the convex bodies (the gauge's offset
        times gauge_scale); a mesh's distance, which needs no inside test."""
        if self.mesh_body is not None:
            return self.mesh_body.surface_distance(x)
        return abs(self.depth_value(x) - 1.0) * self.gauge_scale

    def depth_values(self, points: np.ndarray) -> np.ndarray:
        """depth_value at each row of `points` (n, 3), in one pass."""
        if self.mesh_body is not None:
            return np.array([self.depth_value(p) for p in np.asarray(points, float)])
        local = (np.asarray(points, float) - self.shape.center) @ self._to_local.T
        return (
            np.max(np.abs(local), axis=1) if self.kind == "box" else np.linalg.norm(local, axis=1)
        )

    @cached_property
    def depth_rate(self) -> float:
        return 1.0 if self.kind == "mesh" else 1.0 / float(np.min(self.shape.half_extents))

    @property
    def gauge_scale(self) -> float:
        """Metres per unit of the gauge near the surface (at most: a box's, an ellipsoid's)."""
        return 1.0 if self.kind == "mesh" else float(np.max(self.shape.half_extents))

    def normal_turn(self, point, radius: float) -> float:
        """A bound of the largest angle [rad] between surface normals within `radius` of `point`
        (on the surface)."""
        if self.mesh_body is not None:
            return self.mesh_body.normal_turn(point, radius)
        return radius * self.max_curvature

    @cached_property
    def max_curvature(self) -> float:
        """Upper bound of the surface's curvature [1/m] (0 on a box's faces)."""
        extents = self.shape.half_extents
        return 0.0 if self.kind == "box" else float(np.max(extents) / np.min(extents) ** 2)

    def surface_normal(self, x) -> np.ndarray:
        """Unit outward normal of the gauge's level surface through x (for a box: of the face
        nearest in the gauge)."""
        return self.surface_normals(np.asarray(x, float)[None])[0]

    def surface_normals(self, points: np.ndarray) -> np.ndarray:
        """surface_normal at each row of `points` (n, 3), in one pass (a mesh: its nearest
        triangle's)."""
        if self.mesh_body is not None:
            return np.array([self.mesh_body.normal(p) for p in np.asarray(points, float)])
        local = (np.asarray(points, float) - self.shape.center) @ self._to_local.T
        extents = self.shape.half_extents
        if self.kind == "box":
            rows, axes = np.arange(len(local)), np.argmax(np.abs(local), axis=1)
            gradient = np.zeros_like(local)
            gradient[rows, axes] = np.copysign(1.0, local[rows, axes]) / extents[axes]
        else:
            gradient = local / extents
        normals = gradient @ self.shape.rotation.T
        return normals / np.linalg.norm(normals, axis=1, keepdims=True)

    def entry(self, base, tip) -> np.ndarray | None:
        """Where the segment base -> tip first enters the body, or None if it does not."""
        if self.mesh_body is not None:
            return self._mesh_entry(np.asarray(base, float), np.asarray(tip, float))
        origin = self._local(base)
        direction = self._to_local @ (tip - base)
        if self.kind == "box":
            low, high = 0.0, 1.0
            for o, d in zip(origin, direction):
                if abs(d) < 1e-15:
                    if abs(o) > 1.0:
                        return None
                    continue
                t0, t1 = sorted(((-1.0 - o) / d, (1.0 - o) / d))
                low, high = max(low, t0), min(high, t1)
                if low > high:
                    return None
            t = low
        else:
            a, b, c = direction @ direction, 2.0 * origin @ direction, origin @ origin - 1.0
            if c <= 0.0:
                return np.asarray(base, dtype=float).copy()  # the base is inside already
            discriminant = b * b - 4.0 * a * c
            if a == 0.0 or discriminant < 0.0:
                return None
            t = (-b - math.sqrt(discriminant)) / (2.0 * a)
            if not 0.0 <= t <= 1.0:
                return None
        base = np.asarray(base, dtype=float)
        return base + t * (np.asarray(tip, dtype=float) - base)

    def surface_along(self, points) -> np.ndarray:
        """Each of `points` (n, 3) moved onto the surface along the ray from the centre through
        it (a mesh: where that ray leaves it first; the centre must be inside)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        centre = self.shape.center
        if self.mesh_body is None:
            return centre + (points - centre) / self.depth_values(points)[:, None]
        far = 2.0 * float(np.max(np.linalg.norm(self.mesh_body.vertices - centre, axis=1)))
        moved = []
        for point in points:
            ray = far * (point - centre) / max(float(np.linalg.norm(point - centre)), 1e-300)
            t = self.mesh_body.first_crossing(centre, centre + ray)
            if t is None:  # through a vertex or along an edge, rounded off both sides: aside
                ray = ray + far * 1e-9 * np.array([0.6, 0.8, 0.0])
                t = self.mesh_body.first_crossing(centre, centre + ray)
            if t is None:
                raise ObstacleError(f"{self.name}: its centre is not inside its mesh")
            moved.append(centre + t * ray)
        return np.array(moved).reshape(-1, 3)

    def _mesh_entry(self, base: np.ndarray, tip: np.ndarray) -> np.ndarray | None:
        if self.mesh_body.signed_distance(base) <= 0.0:
            return base.copy()  # the base is inside already
        t = self.mesh_body.first_crossing(base, tip)
        return None if t is None else base + t * (tip - base)


def parse_obstacles(entries, where: str = "scene") -> tuple[Obstacle, ...]:
    """Obstacles from the `obstacles` list of a problem or scene file (raises ObstacleError)."""
    return tuple(Obstacle(shape) for shape in parse_shapes(entries, where))


def patient_body(obstacles) -> Obstacle | None:
    return next((o for o in obstacles if o.is_patient), None)


PORT_ON_SURFACE = 1e-3  # m: how far off the patient body's surface a port may lie
PORT_NORMAL_ANGLE = math.radians(
    5.0
)  # max angle between the port's outward normal and the surface's


def port_violation(body: Obstacle, constraint) -> str:
    """Why the RCM port does not sit on the patient body as the port checks need, or ""."""
    off = body.surface_offset(constraint.point)
    if off > PORT_ON_SURFACE:
        return (
            f"rcm.point {np.round(constraint.point, 4).tolist()} m is not on the surface of "
            f"the patient body {body.name!r} (about {off * 1e3:.0f} mm off; at most "
            f"{PORT_ON_SURFACE * 1e3:g} mm)"
        )
    if not constraint.has_orientation:
        return (
            f"rcm.outward_normal is zero: with the patient body {body.name!r} the port needs "
            "its normal"
        )
    surface = body.surface_normal(constraint.point)
    angle = math.acos(max(-1.0, min(1.0, float(surface @ constraint.outward_normal))))
    if angle > PORT_NORMAL_ANGLE:
        return (
            f"rcm.outward_normal is {math.degrees(angle):.1f} deg from the surface normal "
            f"of {body.name!r} "
            f"at the port {np.round(surface, 4).tolist()} (at most "
            f"{math.degrees(PORT_NORMAL_ANGLE):g} deg)"
        )
    if constraint.max_tilt <= 0.0:
        return (
            f"rcm.max_tilt is 0: with the patient body {body.name!r} it must be positive "
            "(the needle "
            "must not graze the body surface at the port)"
        )
    return ""

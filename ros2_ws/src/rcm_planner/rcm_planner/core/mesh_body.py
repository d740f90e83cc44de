"""A closed triangle mesh as the patient body, the reference's way: the distance from its surface
by coal (its OBB-RSS tree), inside or outside by the generalised winding number (the kernel
decides by pseudo-normals instead: two methods, compared by the equivalence tests), where a
segment first crosses it by Moeller-Trumbore over every triangle at once."""

from __future__ import annotations

import math

import coal
import numpy as np

from iiwa_needle_description.meshes import INSIDE_WINDING, winding_numbers

PROBE_RADIUS = 1e-9  # m: coal measures a point as a sphere this small


class MeshBody:
    """A mesh shape (iiwa_needle_description.Shape, kind mesh) in the base frame."""

    def __init__(self, shape):
        self.vertices = shape.vertices @ shape.rotation.T + shape.center
        self.triangles = np.asarray(shape.triangles, dtype=np.int64)
        self.corners = self.vertices[self.triangles]  # (m, 3, 3)
        cross = np.cross(
            self.corners[:, 1] - self.corners[:, 0], self.corners[:, 2] - self.corners[:, 0]
        )
        self.face_normals = cross / np.maximum(
            np.linalg.norm(cross, axis=1, keepdims=True), 1e-300
        )
        self._tree = coal.BVHModelOBBRSS()
        self._tree.beginModel(len(self.triangles), len(self.vertices))
        self._tree.addVertices(np.ascontiguousarray(self.vertices))
        self._tree.addTriangles(np.ascontiguousarray(self.triangles))
        self._tree.endModel()
        self._probe, self._origin = coal.Sphere(PROBE_RADIUS), coal.Transform3s()
        self._centres = self.corners.mean(axis=1)
        self._reach = np.max(np.linalg.norm(self.corners - self._centres[:, None], axis=2), axis=1)
        self._tree_of_centres = None  # made on first use (normal_turn)

    def _nearest(self, x) -> tuple[float, int]:
        """Distance of x from the surface and the nearest triangle."""
        request, result = coal.DistanceRequest(), coal.DistanceResult()
        request.gjk_tolerance = 1e-12
        at = coal.Transform3s(np.eye(3), np.asarray(x, dtype=float))
        distance = coal.distance(self._tree, self._origin, self._probe, at, request, result)
        return max(0.0, distance + PROBE_RADIUS), int(result.b1)  # b1: the mesh's triangle

    def surface_distance(self, x) -> float:
        """Distance from the surface [m], inside or out."""
        return self._nearest(x)[0]

    def signed_distance(self, x) -> float:
        """Distance from the surface [m], negative inside."""
        distance, _ = self._nearest(x)
        inside = winding_numbers(self.vertices, self.triangles, x)[0] > INSIDE_WINDING
        return -distance if inside else distance

    def normal(self, x) -> np.ndarray:
        """The outward normal of the triangle nearest to x."""
        return self.face_normals[self._nearest(x)[1]]

    def first_crossing(self, a, b) -> float | None:
        """The smallest fraction t in [0, 1] at which a + t (b - a) crosses a triangle."""
        a, d = np.asarray(a, dtype=float), np.asarray(b, dtype=float) - a
        p0, e1, e2 = (
            self.corners[:, 0],
            self.corners[:, 1] - self.corners[:, 0],
            self.corners[:, 2] - self.corners[:, 0],
        )
        h = np.cross(d, e2)
        det = np.einsum("ij,ij->i", e1, h)
        usable = np.abs(det) > 1e-300
        inverse = np.where(usable, 1.0 / np.where(usable, det, 1.0), 0.0)
        s = a - p0
        u = inverse * np.einsum("ij,ij->i", s, h)
        q = np.cross(s, e1)
        v = inverse * (q @ d)
        t = inverse * np.einsum("ij,ij->i", e2, q)
        hit = usable & (u >= 0) & (u <= 1) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)
        return float(t[hit].min()) if np.any(hit) else None

    def normal_turn(self, point, radius: float) -> float:
        """The largest angle [rad] between the normals of two triangles that come within
        `radius` of `point` (facets meet at edges: the normals turn there)."""
        from scipy.spatial import cKDTree

        if self._tree_of_centres is None:
            self._tree_of_centres = cKDTree(self._centres)
        near = self._tree_of_centres.query_ball_point(point, radius + float(np.max(self._reach)))
        near = [
            k for k in near if np.linalg.norm(self._centres[k] - point) <= radius + self._reach[k]
        ]
        normals = self.face_normals[near]
        smallest = float(np.min(normals @ normals.T)) if near else 1.0
        return math.acos(max(-1.0, min(1.0, smallest)))

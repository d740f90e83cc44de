"""The Remote Centre of Motion constraint and the tool-segment geometry it is checked on."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


class ConstraintError(ValueError):
    """A constraint field has a value that cannot be planned with; the message names the field."""


def _vector(value, name: str) -> np.ndarray:
    array = np.array(value, dtype=float).reshape(-1)  # a copy of the caller's
    if array.shape != (3,):
        raise ConstraintError(f"{name} must have 3 components, got {array.size}")
    if not np.isfinite(array).all():
        raise ConstraintError(f"{name} must be finite, got {array.tolist()}")
    return array


def check_known_fields(cls, values: dict, what: str, error: type[Exception] = ValueError) -> dict:
    """values, if every key is a field of the dataclass cls (YAML files, node parameters)."""
    unknown = set(values) - set(cls.__dataclass_fields__)
    if unknown:
        raise error(f"unknown {what}: {sorted(unknown)}")
    return values


@dataclass(frozen=True, eq=False)
class RcmConstraint:
    """The port the straight tool passes through, in the robot base frame (SI units).

    point: port point [m]. outward_normal: unit outward normal of the body wall at the port; the
    tool's base-to-tip direction must point against it (zero = no orientation/tilt check).
    tolerance: max distance [m] of the port from the tool segment. safety_radius [m]: tip inside,
    tool base outside this sphere around the port (0 = off). max_tilt [rad]: max angle between the
    tool axis and the inward normal (0 = half-space check only).
    """

    point: np.ndarray
    outward_normal: np.ndarray = field(default_factory=lambda: np.zeros(3))
    tolerance: float = 0.01
    safety_radius: float = 0.0
    max_tilt: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "point", _vector(self.point, "rcm.point"))
        normal = _vector(self.outward_normal, "rcm.outward_normal")
        norm = math.hypot(*normal.tolist())
        if norm != 0.0 and abs(norm - 1.0) > 1e-6:
            raise ConstraintError(
                f"rcm.outward_normal must be a unit vector (or zero), its norm is {norm:.6g}"
            )
        if norm and abs(norm - 1.0) > 1e-12:  # not again once unit: replace() keeps the value
            normal = normal / norm
        for array in (self.point, normal):
            array.flags.writeable = False  # the key below stays the value
        object.__setattr__(self, "outward_normal", normal)
        for name, low, high in (
            ("tolerance", 0.0, 0.1),
            ("safety_radius", 0.0, 2.0),
            ("max_tilt", 0.0, math.pi / 2),
        ):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value < low or value > high:
                raise ConstraintError(f"rcm.{name} must be in [{low}, {high}], got {value}")
            object.__setattr__(self, name, value)
        if self.tolerance == 0.0:
            raise ConstraintError("rcm.tolerance must be positive")
        object.__setattr__(
            self,
            "_key",
            (
                tuple(self.point.tolist()),
                tuple(self.outward_normal.tolist()),
                self.tolerance,
                self.safety_radius,
                self.max_tilt,
            ),
        )
        if self.max_tilt > 0.0 and not norm:
            raise ConstraintError(
                "rcm.max_tilt needs a unit rcm.outward_normal; the normal is "
                "zero "
                "(zero = no orientation or tilt check)"
            )

    @property
    def has_orientation(self) -> bool:
        return self.key[1] != (0.0, 0.0, 0.0)

    @property
    def key(self) -> tuple:
        """The constraint's value as a tuple of floats: point, normal, tolerance, safety radius,
        tilt."""
        return self._key

    def __eq__(self, other) -> bool:
        return isinstance(other, RcmConstraint) and self.key == other.key

    def __hash__(self) -> int:
        return hash(self.key)

    @classmethod
    def from_dict(cls, values: dict) -> RcmConstraint:
        check_known_fields(cls, values, "rcm fields", ConstraintError)
        if "point" not in values:
            raise ConstraintError("rcm.point is required")
        return cls(**values)


@dataclass(frozen=True)
class ToolGeometry:
    """Where the tool segment (base b to tip t) lies relative to the port p."""

    rcm_distance: float  # [m] distance of p from the segment b-t
    foot: float  # where p projects on the tool axis, as a fraction of b-t (0 = base, 1 = tip)
    axis: np.ndarray  # unit base-to-tip direction
    base_distance: float  # [m] |b - p|
    tip_distance: float  # [m] |t - p|


def tool_geometry(base: np.ndarray, tip: np.ndarray, point: np.ndarray) -> ToolGeometry:
    # Scalar arithmetic on purpose: this runs for every sample of every edge.
    along = tip - base
    length = math.sqrt(along @ along)
    axis = along / length
    to_point = point - base
    foot_m = float(to_point @ axis)
    base_distance = math.sqrt(to_point @ to_point)
    clamped = min(max(foot_m, 0.0), length)
    perpendicular = to_point - foot_m * axis
    rcm_distance = math.sqrt(perpendicular @ perpendicular + (foot_m - clamped) ** 2)
    to_tip = tip - point
    return ToolGeometry(
        rcm_distance, foot_m / length, axis, base_distance, math.sqrt(to_tip @ to_tip)
    )

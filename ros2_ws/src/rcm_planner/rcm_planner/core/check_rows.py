"""The one table of checks: every check's name, unit, how its value and margin are evaluated, and
the requirement a user reads. The Python checker, the compiled kernel and every report loop over
it, so names, order and texts cannot drift apart.

Scalar rows (evaluated from the tool segment base -> tip and the port) come first, in ROW_KINDS
order; a checker uses the subset its settings switch on. Then the aggregate checks: joint limits
and the two kinds of collision pair (self_collision, obstacles), reported by their worst member.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .constraint import RcmConstraint, ToolGeometry, tool_geometry


class ToolState:
    """What the scalar rows of one configuration share: the tool segment, its geometry relative to
    the port, and (lazily) where it enters the patient body."""

    __slots__ = ("base", "tip", "constraint", "patient", "length", "geometry", "_entry")

    def __init__(
        self, base: np.ndarray, tip: np.ndarray, constraint: RcmConstraint, patient, length: float
    ):
        self.base, self.tip, self.constraint, self.patient, self.length = (
            base,
            tip,
            constraint,
            patient,
            length,
        )
        self.geometry: ToolGeometry = tool_geometry(base, tip, constraint.point)
        self._entry = False

    @property
    def cos_inward(self) -> float:
        """Cosine of the angle between the tool axis and the inward normal, clamped to [-1, 1]."""
        return max(-1.0, min(1.0, -float(self.geometry.axis @ self.constraint.outward_normal)))

    @property
    def entry(self) -> np.ndarray | None:
        if self._entry is False:
            self._entry = self.patient.entry(self.base, self.tip)
        return self._entry


def _rcm(t: ToolState) -> tuple[float, float]:
    return t.geometry.rcm_distance, t.constraint.tolerance - t.geometry.rcm_distance


def _rcm_between(t: ToolState) -> tuple[float, float]:
    foot = t.geometry.foot
    return foot, t.length * min(foot, 1.0 - foot)


def _orientation(t: ToolState) -> tuple[float, float]:
    cos_inward = t.cos_inward
    return -cos_inward, math.asin(cos_inward)


def _max_tilt(t: ToolState) -> tuple[float, float]:
    tilt = math.acos(t.cos_inward)
    return tilt, t.constraint.max_tilt - tilt


def _safety_tip(t: ToolState) -> tuple[float, float]:
    return t.geometry.tip_distance, t.constraint.safety_radius - t.geometry.tip_distance


def _safety_base(t: ToolState) -> tuple[float, float]:
    return t.geometry.base_distance, t.geometry.base_distance - t.constraint.safety_radius


def _tip_in_body(t: ToolState) -> tuple[float, float]:
    gauge = t.patient.depth_value(t.tip)
    return gauge, 1.0 - gauge


def _port_crossing(t: ToolState) -> tuple[float, float]:
    entry = t.entry
    if (
        entry is None
    ):  # the needle does not reach into the body: as far from valid as the tolerance
        return math.inf, -t.constraint.tolerance
    crossing = float(np.linalg.norm(entry - t.constraint.point))
    return crossing, t.constraint.tolerance - crossing


@dataclass(frozen=True)
class RowKind:
    """One check. `requirement` is formatted with the row's limit and unit; `evaluate` (scalar rows
    only) gives (value, margin) of a ToolState, margin >= 0 passing, in the row's unit."""

    name: str
    unit: str
    requirement: str
    evaluate: Callable[[ToolState], tuple[float, float]] | None = None

    def requirement_text(self, limit: float) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return self.requirement.format(limit=limit, abs_limit=abs(limit), unit=unit)


ROW_KINDS: tuple[RowKind, ...] = (
    RowKind("rcm", "m", "<= {limit:.6g}{unit}", _rcm),
    RowKind("rcm_between", "", "in (0, 1) along base -> tip", _rcm_between),
    RowKind("orientation", "", "< 0 (tool axis . outward normal)", _orientation),
    RowKind("max_tilt", "rad", "<= {limit:.6g}{unit}", _max_tilt),
    RowKind("safety_tip", "m", "<= {limit:.6g}{unit}", _safety_tip),
    RowKind("safety_base", "m", ">= {limit:.6g}{unit}", _safety_base),
    RowKind("tip_in_body", "", "< 1 (the body's gauge at the tip: 1 = its surface)", _tip_in_body),
    RowKind(
        "port_crossing",
        "m",
        "<= {limit:.6g}{unit} (where the needle enters the body, from the port)",
        _port_crossing,
    ),
)
AGGREGATE_KINDS: tuple[RowKind, ...] = (
    RowKind("joint_limits", "rad", "within +-{abs_limit:.6g}{unit}"),
    RowKind("self_collision", "m", ">= 0{unit}"),
    RowKind("obstacles", "m", ">= 0{unit}"),
)
KINDS = {kind.name: kind for kind in ROW_KINDS + AGGREGATE_KINDS}
ROW_INDEX = {kind.name: index for index, kind in enumerate(ROW_KINDS)}  # the kernel's row ids
PAIR_KINDS = ("self_collision", "obstacles")


@dataclass(frozen=True)
class CheckRow:
    """A scalar row as one checker evaluates it: its kind, limit and per-joint motion bound
    (|change of the value| <= weights @ |dq|, in the row's unit per rad)."""

    kind: RowKind
    limit: float
    weights: np.ndarray

    @property
    def name(self) -> str:
        return self.kind.name


@dataclass(frozen=True)
class CollisionPair:
    """A pair whose distance [m] must stay positive: robot capsule `first` (RobotModel.capsules)
    and, for self_collision, capsule `second`, for obstacles, the checker's obstacle `second`.
    weights bound how fast the distance changes (m per rad of each joint)."""

    kind: str
    first: int
    second: int
    name: str
    weights: np.ndarray


@dataclass(frozen=True)
class CheckValue:
    name: str
    value: float
    limit: float
    margin: float
    unit: str
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.margin >= 0.0

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        requirement = KINDS[self.name].requirement_text(self.limit)
        text = f"{self.name}: {self.value:.6g}{unit} (must be {requirement})"
        return f"{text} [{self.detail}]" if self.detail else text


@dataclass(frozen=True)
class CheckReport:
    values: tuple[CheckValue, ...]

    @property
    def ok(self) -> bool:
        return all(v.ok for v in self.values)

    @property
    def failures(self) -> tuple[CheckValue, ...]:
        return tuple(v for v in self.values if not v.ok)

    def get(self, name: str) -> CheckValue:
        return next(v for v in self.values if v.name == name)

    def message(self) -> str:
        return "; ".join(str(v) for v in self.failures) if self.failures else "all checks pass"


@dataclass(frozen=True)
class EdgeReport:
    ok: bool
    samples: int
    fraction: float  # where along the edge the check stopped (1.0 = whole edge)
    failure: CheckReport | None = None
    reason: str = ""

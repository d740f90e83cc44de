"""Which checks a ValidityChecker does not evaluate, and why: `rcm check` lists every check by
name, those that do not apply in its needle mode or scene marked so."""

from __future__ import annotations

from .check_rows import KINDS, PAIR_KINDS

PORT_ROWS = ("tip_in_body", "port_crossing")
SAFETY_ROWS = ("safety_tip", "safety_base")


def _row_reason(name: str, checker) -> str:
    settings, constraint = checker.settings, checker.constraint
    if settings.needle != "through_port":
        return f"the needle is {settings.needle}: the RCM checks hold only through the port"
    if name in ("orientation", "max_tilt"):
        if not settings.orientation:
            return "checks.orientation is off"
        if not constraint.has_orientation:
            return "the port has no outward normal"
        return "rcm.max_tilt is 0: the half-space check only"
    if name in SAFETY_ROWS:
        return (
            "checks.safety_radius is off"
            if not settings.safety_radius
            else ("rcm.safety_radius is 0")
        )
    if name in PORT_ROWS:
        return "the scene has no patient body" if settings.obstacles else "checks.obstacles is off"
    return "not evaluated"


def _pair_reason(name: str, checker) -> str:
    settings = checker.settings
    if not getattr(settings, name):
        return f"checks.{name} is off"
    return "the scene has no obstacles" if name == "obstacles" else "no pair to check"


def unchecked(checker) -> list[tuple[str, str]]:
    """(name, why) of every check of check_rows.KINDS the checker does not evaluate, in that
    order."""
    rows = {row.name for row in checker.rows}
    pairs = {pair.kind for pair in checker.pairs}
    missing = []
    for name in KINDS:
        if name == "joint_limits":
            if not checker.settings.joint_limits:
                missing.append((name, "checks.joint_limits is off"))
        elif name in PAIR_KINDS:
            if name not in pairs:
                missing.append((name, _pair_reason(name, checker)))
        elif name not in rows:
            missing.append((name, _row_reason(name, checker)))
    return missing

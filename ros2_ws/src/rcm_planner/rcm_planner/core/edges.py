"""The certified edge check's walk along a joint-space segment q0 -> q0 + delta, on margins alone.

Every check is a signed margin m with a bound r on how fast it changes per unit of edge fraction
(checks.py), so a sample with margins m certifies the part of the edge within min(m / r) of it.
The walk chains such balls from 0 to 1: each new sample one expected radius past the covered part,
so that its own ball reaches back, or at the covered part's edge when it does not. Near a limit the
radii shrink; below `min_step` it probes on at doubling distances to find the violation, or gives
the edge up as not certifiable. The compiled kernel runs the same walk.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np


class EdgeStatus(Enum):
    CERTIFIED = "certified"
    START_FAILED = "check failed at the start"
    FAILED = "check failed on the edge"
    NOT_CERTIFIED = "edge not certified"


@dataclass(frozen=True)
class EdgeWalk:
    status: EdgeStatus
    samples: int
    fraction: float  # where along the edge the walk stopped (1.0 = the whole edge)


def not_certified_reason(fraction: float) -> str:
    return (
        f"{EdgeStatus.NOT_CERTIFIED.value}: near {fraction:.1%} of its length it runs closer to a "
        "check's limit than the certified resolution"
    )


def certify(
    margins_at: Callable[[float], np.ndarray], rates: np.ndarray, min_step: float
) -> EdgeWalk:
    """margins_at(s): each check's margin at edge fraction s; rates: their bounds per unit of s."""
    samples = 0

    def radius_at(s: float) -> float:
        """Certified radius (edge fraction) of the sample at s; negative if it fails."""
        nonlocal samples
        samples += 1
        margins = margins_at(s)
        return -1.0 if margins.min() < 0.0 else float((margins / rates).min())

    radius = radius_at(0.0)
    if radius < 0.0:
        return EdgeWalk(EdgeStatus.START_FAILED, samples, 0.0)
    covered = radius
    while covered < 1.0:
        if radius < min_step:
            return _probe(margins_at, covered, min_step, samples)
        ahead = min(1.0, covered + 0.9 * radius)
        ahead_radius = radius_at(ahead)
        if ahead_radius >= 0.0 and ahead - ahead_radius <= covered:
            covered, radius = ahead + ahead_radius, ahead_radius
            continue
        radius = radius_at(covered)
        if radius < 0.0:
            return EdgeWalk(EdgeStatus.FAILED, samples, covered)
        covered += radius
    return EdgeWalk(EdgeStatus.CERTIFIED, samples, 1.0)


def _probe(margins_at, stalled_at: float, min_step: float, samples: int) -> EdgeWalk:
    """Certified steps shrank below min_step: a check nears its limit. Probe a little way on, at
    doubling distances, for the violation; without one the edge grazes a limit closer than can be
    certified."""
    gap = min_step
    while stalled_at + gap <= 1.0:
        samples += 1
        if margins_at(stalled_at + gap).min() < 0.0:
            return EdgeWalk(EdgeStatus.FAILED, samples, stalled_at + gap)
        gap *= 2.0
    return EdgeWalk(EdgeStatus.NOT_CERTIFIED, samples, stalled_at)

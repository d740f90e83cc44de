"""Planning problems (scene, constraint, start, goal) loaded from the package's YAML files."""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .checks import CheckSettings
from .constraint import RcmConstraint
from .obstacles import Obstacle, parse_obstacles


class ProblemError(ValueError):
    """A problem file is missing or malformed; the message names the file and field."""


def config_dir() -> Path:
    """$RCM_CONFIG_DIR, the installed rcm_planner share directory, or the source tree's config/."""
    override = os.environ.get("RCM_CONFIG_DIR")
    if override:
        return Path(override)
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("rcm_planner")) / "config"
    except (ImportError, LookupError, OSError):
        # Not installed or no AMENT_PREFIX_PATH: a source checkout.
        return Path(__file__).resolve().parents[2] / "config"


@dataclass(frozen=True)
class Problem:
    name: str
    constraint: RcmConstraint
    checks: CheckSettings
    start: np.ndarray                    # rad
    goal: np.ndarray                     # rad
    start_raw: np.ndarray | None = None  # the seed's values before projection onto the RCM, rad
    goal_raw: np.ndarray | None = None
    goal_tolerance: float = 0.005        # rad, joint-space L2
    max_iterations: int = 300
    planner_settings: dict = field(default_factory=dict)
    obstacles: tuple[Obstacle, ...] = ()
    home: np.ndarray | None = None       # rad: a pose with the needle outside the body (insertion demos)


def _configuration(section: dict, where: str) -> tuple[np.ndarray, np.ndarray | None]:
    """`q` in rad, or only `raw_deg` (used as is, in rad). Returns (q, raw in rad or None)."""
    if not isinstance(section, dict) or not ({"q", "raw_deg"} & set(section)):
        raise ProblemError(f"{where} needs 'q' (rad) or 'raw_deg' (deg)")
    raw = np.radians(np.asarray(section["raw_deg"], dtype=float)) if "raw_deg" in section else None
    q = np.asarray(section["q"], dtype=float) if "q" in section else raw
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise ProblemError(f"{where} must be 7 finite joint angles, got {q.tolist()}")
    return q, raw


def problem_path(name_or_path: str | os.PathLike) -> Path:
    """The file of a problem given by name (a YAML in the config directory, e.g. 'seed_strict') or path."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = config_dir() / f"{name_or_path}.yaml"
    if not path.is_file():
        known = ", ".join(available_problems()) or "none"
        raise ProblemError(f"problem {name_or_path!r} not found (looked for {path}; known: {known})")
    return path


def load_problem(name_or_path: str | os.PathLike) -> Problem:
    """Load a problem by name (a YAML in the config directory, e.g. 'seed_strict') or by path."""
    path = problem_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
        start, start_raw = _configuration(data.get("start"), f"{path.name}: start")
        goal, goal_raw = _configuration(data.get("goal"), f"{path.name}: goal")
        constraint = RcmConstraint.from_dict(data["rcm"])
        checks = CheckSettings.from_dict(data.get("checks", {}))
        obstacles = parse_obstacles(data.get("obstacles") or [], path.name)
        home = _configuration(data["home"], f"{path.name}: home")[0] if "home" in data else None
        goal_tolerance = float(data.get("goal_tolerance", 0.005))
        if not (math.isfinite(goal_tolerance) and goal_tolerance > 0):
            raise ProblemError(f"{path.name}: goal_tolerance must be positive")
        return Problem(name=data.get("name", path.stem), constraint=constraint, checks=checks,
                       start=start, goal=goal, start_raw=start_raw, goal_raw=goal_raw,
                       goal_tolerance=goal_tolerance,
                       max_iterations=int(data.get("max_iterations", 300)),
                       planner_settings=dict(data.get("planner_settings") or {}), obstacles=obstacles,
                       home=home)
    except ProblemError:
        raise
    except (KeyError, TypeError, ValueError, yaml.YAMLError) as error:
        raise ProblemError(f"{path}: {error}") from error


def available_problems() -> list[str]:
    directory = config_dir()
    if not directory.is_dir():
        return []
    return sorted(p.stem for p in directory.glob("*.yaml")
                  if "rcm" in (yaml.safe_load(p.read_text()) or {}))

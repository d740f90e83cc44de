"""The planner's settings: node-level values and every planner's parameters. Their defaults live in
one place, config/planner_node.yaml (the ROS parameter file planner_node declares and the offline
tools read); a missing, misspelt or malformed key is an error naming it."""
from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

from .checks import CheckSettings
from .constraint import check_known_fields
from .search import PLANNER_CLASSES, PLANNER_NAMES, parse_settings


def config_dir() -> Path:
    """rcm_planner's installed share/config directory (planner_node.yaml), or the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory("rcm_planner")) / "config"
    except (ImportError, LookupError, OSError):   # not installed: a source checkout
        return Path(__file__).resolve().parents[2] / "config"


@dataclass(frozen=True)
class PlannerSettings:
    """planner_node's parameters (see config/planner_node.yaml for each one's meaning and unit)."""
    problem: str
    default_planner: str
    time_limit: float
    velocity_scale: float
    acceleration_limit: float
    trajectory_period: float
    shortcut_attempts: int
    densify_gap: float
    execution_margin: float
    approach_distance: float
    insertion_depth: float
    insertion_speed: float
    insertion_acceleration: float
    insertion_step: float
    checks: dict        # CheckSettings fields overriding the problem's
    planners: dict      # planner name -> its settings (search.ConnectSettings, SeedSettings, ...)

    @classmethod
    def load(cls, path: str | Path | None = None) -> "PlannerSettings":
        path = Path(path) if path else config_dir() / "planner_node.yaml"
        try:
            values = yaml.safe_load(path.read_text())["planner_node"]["ros__parameters"]
        except (OSError, yaml.YAMLError, KeyError, TypeError) as error:
            raise ValueError(f"cannot read planner settings {path}: {error}") from None
        return cls.from_dict(values)

    @classmethod
    def from_dict(cls, values: dict) -> "PlannerSettings":
        """From nested values as in the YAML (planners.<name>.<key>); ValueError names what is wrong."""
        check_known_fields(cls, values, "planner settings")
        missing = set(cls.__dataclass_fields__) - set(values)
        if missing:
            raise ValueError(f"planner settings: missing {sorted(missing)}")
        check_known_fields(CheckSettings, values["checks"], "checks")
        planners = values["planners"]
        if set(planners) != set(PLANNER_NAMES):
            raise ValueError(f"planner settings: planners must be exactly {', '.join(PLANNER_NAMES)}; got "
                             f"{', '.join(sorted(planners))}")
        if values["default_planner"] not in PLANNER_CLASSES:
            raise ValueError(f"default_planner {values['default_planner']!r} is not one of {', '.join(PLANNER_NAMES)}")
        parsed = {name: parse_settings(name, dict(planners[name])) for name in PLANNER_NAMES}
        return cls(**{**values, "checks": dict(values["checks"]), "planners": parsed})

    def as_dict(self) -> dict:
        """Nested plain values, as in the YAML (planner_node declares them as parameters)."""
        values = asdict(self)
        values["planners"] = {name: asdict(settings) for name, settings in self.planners.items()}
        return values

"""Scenarios: one robot, one controller, a duration and any number of disturbances.

A scenario is plain data (a frozen dataclass, or a TOML file of the same shape)::

    controller = "stepping"          # postural | stepping
    sim_time = 5.0                   # s
    robot = "paper_humanoid"
    engine = "mujoco"                # mujoco | bullet
    [[pushes]]
    force = 170.0                    # N
    duration = 0.5                   # s
    direction = 0.0                  # deg, where the force points (0 = forward, 90 = left)
    start = 0.5                      # s
    body = "trunk"
    [[boxes]]
    mass = 3.0                       # kg
    size = 0.2                       # m (cube edge)
    speed = 6.0                      # m/s
    direction = 180.0                # deg, where the box comes from
    height = 1.1                     # m
    start = 1.0                      # s
    [config]                         # optional controller overrides, tables mirror ControllerConfig
    stepping.alpha_m = 0.04
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import flatten, load_toml
from ..control.controller import CONTROLLER_KINDS
from ..errors import InvalidInputError, UnknownNameError, require_positive
from ..model.description import check_robot
from ..sim.disturbances import BoxThrow, Push
from ..sim.engines import DEFAULT_ENGINE, check_engine

DEFAULT_ROBOT = "paper_humanoid"


@dataclass(frozen=True)
class Scenario:
    """What to simulate.

    Attributes:
        robot: shipped robot name.
        controller: "postural" or "stepping".
        sim_time_s: simulated duration.
        pushes, boxes: disturbances.
        config_overrides: dotted controller-config overrides (``{"stepping.alpha_m": 0.05}``).
        stop_on_fall_s: stop this long after a fall is detected (the rest is not informative).
        engine: the physics engine, "mujoco" or "bullet".
    """

    robot: str = DEFAULT_ROBOT
    controller: str = "stepping"
    sim_time_s: float = 5.0
    pushes: tuple[Push, ...] = ()
    boxes: tuple[BoxThrow, ...] = ()
    config_overrides: dict[str, Any] = field(default_factory=dict)
    stop_on_fall_s: float = 0.5
    engine: str = DEFAULT_ENGINE

    def __post_init__(self) -> None:
        check_engine(self.engine)
        check_robot(self.robot)
        if self.controller not in CONTROLLER_KINDS:
            raise UnknownNameError("controller", self.controller, CONTROLLER_KINDS)
        require_positive("sim_time", self.sim_time_s)


_PUSH_KEYS = {
    "force": "force_n",
    "duration": "duration_s",
    "direction": "direction_deg",
    "start": "start_s",
    "body": "body",
}
_BOX_KEYS = {
    "mass": "mass_kg",
    "size": "size_m",
    "speed": "speed_mps",
    "direction": "direction_deg",
    "height": "height_m",
    "start": "start_s",
    "body": "target_body",
}


def _build(kind: str, cls: type, keys: dict[str, str], table: dict[str, Any], index: int) -> Any:
    unknown = sorted(set(table) - set(keys))
    if unknown:
        raise InvalidInputError(
            f"[[{kind}]] #{index + 1}: unknown keys {unknown}; allowed: {sorted(keys)}"
        )
    try:
        return cls(**{keys[k]: v for k, v in table.items()})
    except TypeError as exc:
        raise InvalidInputError(f"[[{kind}]] #{index + 1}: {exc}") from None


def scenario_from_dict(raw: dict[str, Any]) -> Scenario:
    """Build a scenario from the TOML-shaped dict described in the module docstring."""
    allowed = {"controller", "sim_time", "robot", "engine", "pushes", "boxes", "config"}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise InvalidInputError(f"scenario: unknown keys {unknown}; allowed: {sorted(allowed)}")
    pushes = tuple(
        _build("pushes", Push, _PUSH_KEYS, p, i) for i, p in enumerate(raw.get("pushes", []))
    )
    boxes = tuple(
        _build("boxes", BoxThrow, _BOX_KEYS, b, i) for i, b in enumerate(raw.get("boxes", []))
    )
    return Scenario(
        robot=raw.get("robot", DEFAULT_ROBOT),
        controller=raw.get("controller", "stepping"),
        sim_time_s=float(raw.get("sim_time", 5.0)),
        pushes=pushes,
        boxes=boxes,
        config_overrides=flatten(raw.get("config", {})),
        engine=raw.get("engine", DEFAULT_ENGINE),
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file."""
    return scenario_from_dict(load_toml(path))

"""Scenarios: one robot, one controller, a duration and any number of disturbances.

A scenario is plain data (a frozen dataclass, or a TOML file of the same shape)::

    controller = "stepping"          # postural | stepping | capture-point
    sim_time = 5.0                   # s
    robot = "paper_humanoid"
    engine = "mujoco"                # mujoco | bullet
    [[pushes]]
    force = 170.0                    # N
    duration = 0.5                   # s
    direction = 0.0                  # deg, where the force points (0 = forward, 90 = left)
    start = 0.5                      # s
    body = "trunk"                   # optional; default: the robot's trunk_body
    [[boxes]]
    mass = 3.0                       # kg
    size = 0.2                       # m (cube edge)
    speed = 6.0                      # m/s
    direction = 180.0                # deg, where the box comes from
    height = 1.1                     # m
    start = 1.0                      # s
    [config]                         # optional controller overrides, tables mirror ControllerConfig
    stepping.alpha_stance_widths = 0.25
    [mismatch]                       # optional: how the simulated robot departs from its model
    mass_scale = 1.1                 # (reactive_stepping.sim.mismatch.PlantMismatch)
    friction = 0.5
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from ..config import flatten, load_toml
from ..control.controller import CONTROLLER_KINDS
from ..errors import InvalidInputError, UnknownNameError
from ..model.description import check_robot
from ..sim.disturbances import BoxThrow, Push
from ..sim.engines import DEFAULT_ENGINE, check_engine
from ..sim.mismatch import NO_MISMATCH, PlantMismatch, mismatch_from_mapping

DEFAULT_ROBOT = "paper_humanoid"
#: Simulated time of a run: at least 10 physics steps, at most 10 minutes (s).
MIN_SIM_TIME_S = 0.01
MAX_SIM_TIME_S = 600.0
#: Most boxes in one run (each is a body of the simulated model).
MAX_BOXES = 100
#: Physically meaningful disturbances, relative to the robot (mass m, weight m g): a push's
#: force at most MAX_FORCE_WEIGHTS × m g, its impulse (a box's momentum) at most
#: m × MAX_DELTA_V_MPS (about 4 times the LIP bound of a humanoid with unlimited steps, DESIGN
#: §5), a box at most as heavy as the robot.
MAX_FORCE_WEIGHTS = 10.0
MAX_DELTA_V_MPS = 10.0


def check_sim_time(name: str, value: object) -> float:
    """``value`` as a float if it is a number in [MIN_SIM_TIME_S, MAX_SIM_TIME_S]."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInputError(f"{name} must be a number of seconds, got {value!r}")
    number = float(value)
    if not (math.isfinite(number) and MIN_SIM_TIME_S <= number <= MAX_SIM_TIME_S):
        raise InvalidInputError(
            f"{name} must be {MIN_SIM_TIME_S:g}..{MAX_SIM_TIME_S:g} s, got {value!r}"
        )
    return number


@cache
def robot_mass_kg(robot: str) -> float:
    """The robot's total mass (kg), from its simulated model."""
    import mujoco

    from ..model.description import load_robot

    model = mujoco.MjModel.from_xml_path(str(load_robot(robot).mjcf_path))
    return float(sum(model.body_mass))


def check_disturbance_limits(scenario: Scenario) -> None:
    """Reject pushes and boxes beyond anything meaningful for the robot (the limits above)."""
    if not scenario.pushes and not scenario.boxes:
        return
    mass = robot_mass_kg(scenario.robot)
    max_force = MAX_FORCE_WEIGHTS * mass * 9.81
    max_impulse = MAX_DELTA_V_MPS * mass
    for i, p in enumerate(scenario.pushes):
        if p.force_n > max_force:
            raise InvalidInputError(
                f"push #{i + 1} force {p.force_n:g} N is beyond anything meaningful for robot "
                f"{scenario.robot!r}: at most {MAX_FORCE_WEIGHTS:g} times its weight "
                f"({max_force:.0f} N) allowed"
            )
        if p.impulse_ns > max_impulse:
            raise InvalidInputError(
                f"push #{i + 1} impulse {p.impulse_ns:g} N·s is beyond anything meaningful for "
                f"robot {scenario.robot!r}: at most its mass × {MAX_DELTA_V_MPS:g} m/s "
                f"({max_impulse:.0f} N·s) allowed"
            )
    for i, b in enumerate(scenario.boxes):
        if b.mass_kg > mass or b.momentum_ns > max_impulse:
            raise InvalidInputError(
                f"box #{i + 1} ({b.mass_kg:g} kg at {b.speed_mps:g} m/s) is beyond anything "
                f"meaningful for robot {scenario.robot!r}: at most its mass ({mass:.1f} kg) "
                f"and a momentum of {max_impulse:.0f} N·s allowed"
            )


@dataclass(frozen=True)
class Scenario:
    """What to simulate.

    Attributes:
        robot: shipped robot name.
        controller: "postural" or "stepping".
        sim_time_s: simulated duration.
        pushes, boxes: disturbances.
        config_overrides: dotted controller-config overrides
            (``{"stepping.alpha_stance_widths": 0.25}``).
        stop_on_fall_s: stop this long after a fall is detected (the rest is not informative).
        engine: the physics engine, "mujoco" or "bullet".
        mismatch: how the simulated robot departs from the controller's model (default: not at
            all).
    """

    robot: str = DEFAULT_ROBOT
    controller: str = "stepping"
    sim_time_s: float = 5.0
    pushes: tuple[Push, ...] = ()
    boxes: tuple[BoxThrow, ...] = ()
    config_overrides: dict[str, Any] = field(default_factory=dict)
    stop_on_fall_s: float = 0.5
    engine: str = DEFAULT_ENGINE
    mismatch: PlantMismatch = NO_MISMATCH

    def __post_init__(self) -> None:
        check_engine(self.engine)
        if not isinstance(self.mismatch, PlantMismatch):
            raise InvalidInputError(f"mismatch must be a PlantMismatch, got {self.mismatch!r}")
        try:
            check_robot(self.robot)
        except OSError as exc:  # a path the system cannot look up (a name over 255 bytes, ...)
            shown = self.robot if len(self.robot) <= 80 else self.robot[:60] + "..."
            raise InvalidInputError(
                f"robot {shown!r} cannot be looked up ({exc.strerror or type(exc).__name__}); "
                "give a shipped robot's name or the path of a robot .toml file"
            ) from None
        if self.controller not in CONTROLLER_KINDS:
            raise UnknownNameError("controller", self.controller, CONTROLLER_KINDS)
        check_sim_time("sim_time", self.sim_time_s)
        if len(self.boxes) > MAX_BOXES:
            raise InvalidInputError(f"at most {MAX_BOXES} boxes allowed, got {len(self.boxes)}")
        starts = [("push", i, p.start_s) for i, p in enumerate(self.pushes)]
        starts += [("box", i, b.start_s) for i, b in enumerate(self.boxes)]
        for kind, i, start in starts:
            if start >= self.sim_time_s:
                raise InvalidInputError(
                    f"{kind} #{i + 1} starts at {start:g} s, after the end of the run "
                    f"(sim_time {self.sim_time_s:g} s); it must start before the end"
                )
        check_disturbance_limits(self)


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


def _number(where: str, value: Any) -> float:
    """A TOML number (integer or float; not a string, a boolean or a list)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInputError(f"{where} must be a number, got {value!r}")
    return float(value)


def _name(where: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise InvalidInputError(f"{where} must be a non-empty string, got {value!r}")
    return value


def _tables(where: str, value: Any) -> list[dict[str, Any]]:
    """An array of tables (``[[pushes]]``)."""
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise InvalidInputError(
            f"{where} must be an array of tables ([[{where}]] sections), got {value!r}"
        )
    return value


def _build(kind: str, cls: type, keys: dict[str, str], table: dict[str, Any], index: int) -> Any:
    where = f"[[{kind}]] #{index + 1}"
    unknown = sorted(set(table) - set(keys))
    if unknown:
        raise InvalidInputError(f"{where}: unknown keys {unknown}; allowed: {sorted(keys)}")
    values = {
        keys[k]: _name(f"{where} {k}", v) if k == "body" else _number(f"{where} {k}", v)
        for k, v in table.items()
    }
    try:
        return cls(**values)
    except TypeError as exc:
        raise InvalidInputError(f"{where}: {exc}") from None
    except InvalidInputError as exc:
        raise InvalidInputError(f"{where}: {exc}") from None


def scenario_from_dict(raw: dict[str, Any]) -> Scenario:
    """Build a scenario from the TOML-shaped dict described in the module docstring.

    Every value must have its TOML type: numbers are numbers (``force = "100"`` and
    ``sim_time = true`` are rejected), names are strings, ``pushes`` and ``boxes`` arrays of
    tables, ``config`` a table.
    """
    allowed = {"controller", "sim_time", "robot", "engine", "pushes", "boxes", "config", "mismatch"}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise InvalidInputError(f"scenario: unknown keys {unknown}; allowed: {sorted(allowed)}")
    pushes = tuple(
        _build("pushes", Push, _PUSH_KEYS, p, i)
        for i, p in enumerate(_tables("pushes", raw.get("pushes", [])))
    )
    boxes_raw = _tables("boxes", raw.get("boxes", []))
    if len(boxes_raw) > MAX_BOXES:
        raise InvalidInputError(f"boxes: at most {MAX_BOXES} allowed, got {len(boxes_raw)}")
    boxes = tuple(_build("boxes", BoxThrow, _BOX_KEYS, b, i) for i, b in enumerate(boxes_raw))
    config = raw.get("config", {})
    if not isinstance(config, dict):
        raise InvalidInputError(
            f"config must be a table of controller overrides ([config]), got {config!r}"
        )
    mismatch = raw.get("mismatch", {})
    if not isinstance(mismatch, dict):
        raise InvalidInputError(
            f"mismatch must be a table of plant-model differences ([mismatch]), got {mismatch!r}"
        )
    return Scenario(
        mismatch=mismatch_from_mapping(mismatch),
        robot=_name("robot", raw.get("robot", DEFAULT_ROBOT)),
        controller=_name("controller", raw.get("controller", "stepping")),
        sim_time_s=check_sim_time("sim_time", raw.get("sim_time", 5.0)),
        pushes=pushes,
        boxes=boxes,
        config_overrides=flatten(config),
        engine=_name("engine", raw.get("engine", DEFAULT_ENGINE)),
    )


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file."""
    return scenario_from_dict(load_toml(path))

"""How the simulated robot differs from what its controller knows: model mismatch (issue 15).

A real robot is not its model. :class:`PlantMismatch` says how the simulated plant departs from
the description the controller is built from, so that a campaign can measure what the
controller's recovery owes to a perfect model:

- ``mass_scale``: every link of the simulated robot weighs this many times its described mass
  (inertias scaled alike, so the CoM stays where it was): a payload or a wrong model. The
  controller's Pinocchio model keeps the described masses.
- ``friction``: the Coulomb coefficient between the soles and the floor in the simulator
  (None: the description's, which the controller assumes). MuJoCo takes the larger of a
  contact's two coefficients and Bullet their product, so the floor and the robot's geoms are
  both set (MuJoCo) or the robot's links to μ against a floor of 1 (Bullet).
- ``force_noise_n`` / ``moment_noise_nm``: zero-mean Gaussian noise, this standard deviation
  per axis, on every foot's force/torque reading (world axes; isotropic, so the frame does not
  matter).
- ``joint_position_noise_rad`` / ``joint_velocity_noise_radps``: the same on the measured joint
  positions and velocities.
- ``actuation_delay_s``: the torques reach the motors this late, in whole physics steps
  (``round(delay / dt)``); until the first command is that old, the first command is applied.
- ``noise_seed``: the seed of the noise (a run is deterministic for a given seed).

The noise and the delay act between the simulator and the controller (:class:`SensorNoise`,
:class:`ActuationDelay`); the mass and the friction are the engines' (:func:`robot_mass_scale`
in each backend). The default, :data:`NO_MISMATCH`, changes nothing: not a bit of any run.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ..errors import InvalidInputError
from ..model.state import FootSensing, RobotState

#: Ranges accepted for each field (a physically sensible model error, not a simulator crash).
RANGES: dict[str, tuple[float, float]] = {
    "mass_scale": (0.5, 2.0),
    "friction": (0.05, 2.0),
    "force_noise_n": (0.0, 100.0),
    "moment_noise_nm": (0.0, 20.0),
    "joint_position_noise_rad": (0.0, 0.1),
    "joint_velocity_noise_radps": (0.0, 5.0),
    "actuation_delay_s": (0.0, 0.05),
    "noise_seed": (0, 2**32 - 1),
}


@dataclass(frozen=True)
class PlantMismatch:
    """See the module docstring; every field's default is "no mismatch"."""

    mass_scale: float = 1.0
    friction: float | None = None
    force_noise_n: float = 0.0
    moment_noise_nm: float = 0.0
    joint_position_noise_rad: float = 0.0
    joint_velocity_noise_radps: float = 0.0
    actuation_delay_s: float = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "friction" and value is None:
                continue
            low, high = RANGES[f.name]
            integral = f.name == "noise_seed"
            kind_ok = not isinstance(value, bool) and (
                isinstance(value, int) if integral else isinstance(value, int | float)
            )
            if not kind_ok or not (low <= value <= high) or not math.isfinite(value):
                kind = "an integer" if integral else "a number"
                raise InvalidInputError(
                    f"mismatch.{f.name} must be {kind} in [{low:g}, {high:g}], got {value!r}"
                )

    @property
    def is_none(self) -> bool:
        """True when the plant is exactly the model (the default)."""
        return self == NO_MISMATCH

    @property
    def noisy(self) -> bool:
        return any(
            getattr(self, name) > 0.0
            for name in (
                "force_noise_n",
                "moment_noise_nm",
                "joint_position_noise_rad",
                "joint_velocity_noise_radps",
            )
        )

    def changed(self) -> dict[str, Any]:
        """The fields that differ from the default, by name (for keys, commands and files)."""
        return {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if getattr(self, f.name) != getattr(NO_MISMATCH, f.name)
        }

    def delay_steps(self, timestep_s: float) -> int:
        """The actuation delay in whole physics steps."""
        return round(self.actuation_delay_s / timestep_s)


NO_MISMATCH = PlantMismatch()


def mismatch_from_mapping(values: dict[str, Any], where: str = "mismatch") -> PlantMismatch:
    """A :class:`PlantMismatch` from ``{field: value}`` (a TOML table or parsed ``--mismatch``
    options): unknown keys and values of the wrong type are an :class:`InvalidInputError`."""
    allowed = sorted(f.name for f in fields(PlantMismatch))
    unknown = sorted(set(values) - set(allowed))
    if unknown:
        raise InvalidInputError(f"{where}: unknown keys {unknown}; allowed: {allowed}")
    return replace(NO_MISMATCH, **values)


def parse_mismatch_options(items: list[str]) -> PlantMismatch:
    """``["mass_scale=1.1", "friction=0.5"]`` (repeatable ``--mismatch KEY=VALUE``) as a
    :class:`PlantMismatch`; numbers only (``noise_seed`` an integer)."""
    values: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key, text = key.strip(), text.strip()
        if not sep or not key or not text:
            raise InvalidInputError(
                f"--mismatch expects KEY=VALUE (e.g. mass_scale=1.1), got {item!r}"
            )
        try:
            value: Any = int(text) if key == "noise_seed" else float(text)
        except ValueError:
            kind = "an integer" if key == "noise_seed" else "a number"
            raise InvalidInputError(f"--mismatch {key} must be {kind}, got {text!r}") from None
        values[key] = value
    return mismatch_from_mapping(values, "--mismatch")


class SensorNoise:
    """Adds the mismatch's sensor noise to each measured state (a fresh draw every call, from
    one generator seeded with ``noise_seed``: the same run is the same bit for bit)."""

    def __init__(self, mismatch: PlantMismatch) -> None:
        self._m = mismatch
        self._rng = np.random.default_rng(mismatch.noise_seed)

    def measure(self, state: RobotState) -> RobotState:
        """``state`` as the noisy sensors read it."""
        m, rng = self._m, self._rng
        n = state.joint_positions_rad.shape[0]
        q = state.joint_positions_rad + m.joint_position_noise_rad * rng.standard_normal(n)
        v = state.joint_velocities_radps + m.joint_velocity_noise_radps * rng.standard_normal(n)
        feet = {}
        for name, reading in state.feet.items():  # the backend's order: the description's
            feet[name] = FootSensing(
                force_in_world_n=reading.force_in_world_n
                + m.force_noise_n * rng.standard_normal(3),
                torque_at_sole_in_world_nm=reading.torque_at_sole_in_world_nm
                + m.moment_noise_nm * rng.standard_normal(3),
            )
        return replace(state, joint_positions_rad=q, joint_velocities_radps=v, feet=feet)


class ActuationDelay:
    """The torques applied ``steps`` physics steps after they were commanded (a FIFO); the
    first command stands in for the ones before it."""

    def __init__(self, steps: int) -> None:
        self._steps = steps
        self._queue: deque[np.ndarray] = deque()

    def apply(self, command_nm: np.ndarray) -> np.ndarray:
        """The torques to apply now, given this step's command."""
        if self._steps == 0:
            return command_nm
        if not self._queue:
            self._queue.extend([command_nm] * self._steps)
        self._queue.append(command_nm)
        return self._queue.popleft()

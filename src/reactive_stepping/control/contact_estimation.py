"""Per-foot contact from force sensing with hysteresis, fused with the sole's height.

*Loaded*: a foot becomes loaded when its measured normal force exceeds ``touchdown_force_n`` and
unloaded when the force drops below ``liftoff_force_n``; in between it keeps its previous state.
*On the ground*: loaded, or its sole (from forward kinematics of the measured state) is within
``ground_height_m`` of the ground. An unloaded foot resting flat on the ground still belongs to
the support polygon: dropping it when a push shifts all the weight to the other foot would shrink
the polygon to one sole exactly when the robot needs both. Touchdown is detected from loading.
This uses what a real robot has (F/T sensors and joint encoders); no simulator contact list.
"""

from __future__ import annotations

from collections.abc import Callable

from ..model.state import RobotState
from .config import ContactConfig


class ContactEstimator:
    """Stateful contact flags, one per foot."""

    def __init__(self, foot_names: tuple[str, ...], config: ContactConfig) -> None:
        if config.liftoff_force_n > config.touchdown_force_n:
            raise ValueError(
                f"contact.liftoff_force_n ({config.liftoff_force_n}) must not exceed "
                f"contact.touchdown_force_n ({config.touchdown_force_n})"
            )
        self.config = config
        self.foot_names = foot_names
        self._in_contact = dict.fromkeys(foot_names, True)

    def reset(self, in_contact: bool = True) -> None:
        self._in_contact = dict.fromkeys(self.foot_names, in_contact)

    def update(self, state: RobotState) -> dict[str, bool]:
        """Loaded flags after this measurement."""
        flags = self._in_contact
        feet = state.feet
        liftoff, touchdown = self.config.liftoff_force_n, self.config.touchdown_force_n
        for name in self.foot_names:
            fz = feet[name].normal_force_n
            flags[name] = fz >= liftoff if flags[name] else fz > touchdown
        return dict(flags)

    def feet_on_ground(
        self, loaded: dict[str, bool], sole_height_m: Callable[[str], float]
    ) -> tuple[str, ...]:
        """The feet on the ground, in foot order: loaded, or flat on the ground within
        ``ground_height_m`` (``sole_height_m(foot)``, the height of its lowest sole corner, is
        asked for the unloaded feet only)."""
        if all(loaded.values()):  # the usual tick: every foot loaded, no height needed
            return self.foot_names
        ground_m = self.config.ground_height_m
        return tuple(f for f in self.foot_names if loaded[f] or sole_height_m(f) <= ground_m)

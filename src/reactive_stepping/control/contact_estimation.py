"""Per-foot contact from force sensing with hysteresis, fused with the sole's height.

*Loaded*: a foot becomes loaded when its measured normal force exceeds the touchdown force
(``contact.touchdown_force_weights`` × the robot's weight) and unloaded when the force drops below
the lift-off force (``liftoff_force_weights``); in between it keeps its previous state. *On the
ground*: loaded, or its sole (from forward kinematics of the measured state) is within the ground
height (``ground_height_leg_lengths`` × the leg length) of the ground. An unloaded foot resting flat
on the ground still belongs to the support polygon: dropping it when a push shifts all the weight to
the other foot would shrink the polygon to one sole exactly when the robot needs both. Touchdown is
detected from loading. This uses what a real robot has (F/T sensors and joint encoders); no
simulator contact list.
"""

from __future__ import annotations

from collections.abc import Callable

from ..model.state import RobotState
from .config import ContactConfig


class ContactEstimator:
    """Stateful contact flags, one per foot."""

    def __init__(
        self,
        foot_names: tuple[str, ...],
        config: ContactConfig,
        weight_n: float,
        leg_length_m: float,
    ) -> None:
        if config.liftoff_force_weights > config.touchdown_force_weights:
            raise ValueError(
                f"contact.liftoff_force_weights ({config.liftoff_force_weights}) must not exceed "
                f"contact.touchdown_force_weights ({config.touchdown_force_weights})"
            )
        self.config = config
        self.foot_names = foot_names
        #: (lift-off, touchdown) normal forces, N.
        self.thresholds_n = (
            config.liftoff_force_weights * weight_n,
            config.touchdown_force_weights * weight_n,
        )
        #: an unloaded sole this close to the ground is still on it, m.
        self.ground_height_m = config.ground_height_leg_lengths * leg_length_m
        self._in_contact = dict.fromkeys(foot_names, True)

    def reset(self, in_contact: bool = True) -> None:
        self._in_contact = dict.fromkeys(self.foot_names, in_contact)

    def update(self, state: RobotState) -> dict[str, bool]:
        """Loaded flags after this measurement."""
        flags = self._in_contact
        feet = state.feet
        liftoff, touchdown = self.thresholds_n
        for name in self.foot_names:
            fz = feet[name].normal_force_n
            flags[name] = fz >= liftoff if flags[name] else fz > touchdown
        return dict(flags)

    def feet_on_ground(
        self, loaded: dict[str, bool], sole_height_m: Callable[[str], float]
    ) -> tuple[str, ...]:
        """The feet on the ground, in foot order: loaded, or flat on the ground within
        :attr:`ground_height_m` (``sole_height_m(foot)``, the height of its lowest sole corner, is
        asked for the unloaded feet only)."""
        if all(loaded.values()):  # the usual tick: every foot loaded, no height needed
            return self.foot_names
        ground_m = self.ground_height_m
        return tuple(f for f in self.foot_names if loaded[f] or sole_height_m(f) <= ground_m)

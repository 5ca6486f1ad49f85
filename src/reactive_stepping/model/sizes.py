"""A robot's sizes, the units its relative settings are expressed in (DESIGN.md §1).

:class:`RobotSizes` is computed by :class:`~.dynamics.RobotModel` from its standing
configuration (both soles flat on the ground, upright base), so that every robot, bundled or
built from a URDF, gets the same definitions:

- ``leg_length_m``: distance from the hip joint to the sole centre, standing, mean of the legs;
  the hip joint is the origin of the leg's first joint (the one nearest the pelvis);
- ``com_height_m`` (z₀): CoM height above the ground, standing;
- ``stance_width_m``: distance between the two sole centres, standing;
- ``sole_length_m``, ``sole_width_m``: the sole rectangle (the smallest over the feet);
- ``mass_kg``: total mass; ``gravity_mps2``: |g| of the model;
- ``widest_stance_m``: the widest stance (distance between the sole centres, side by side) in
  which the legs hold both soles flat, the upright base and the CoM at z₀ over the inner edge of
  one sole with every joint in its range (:func:`~.standing.widest_stance_m`; the legs' roll
  range sets it): from a wider stance one foot cannot be lifted without a joint at its stop;
- ``natural_frequency_radps``: ω = √(g / z₀) (the linear inverted pendulum's), and
  ``time_constant_s`` = 1/ω; ``weight_n`` = m g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RobotSizes:
    """A robot's sizes, standing (see the module docstring for each definition)."""

    mass_kg: float
    com_height_m: float
    leg_length_m: float
    stance_width_m: float
    sole_length_m: float
    sole_width_m: float
    gravity_mps2: float = 9.81
    widest_stance_m: float = math.inf

    @property
    def natural_frequency_radps(self) -> float:
        """ω = √(g / z₀)."""
        return math.sqrt(self.gravity_mps2 / self.com_height_m)

    @property
    def time_constant_s(self) -> float:
        """1 / ω."""
        return 1.0 / self.natural_frequency_radps

    @property
    def weight_n(self) -> float:
        """m g."""
        return self.mass_kg * self.gravity_mps2

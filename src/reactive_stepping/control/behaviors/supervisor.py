"""The supervisor (paper Sec. III, Fig. 3): postural balance or a reactive step.

Stepping is triggered when the trigger indicator (d_l = d_k = 1.14 ω) leaves the support polygon of
the feet in contact; after each touchdown the same test decides again, another step or postural
balance, so that a strong push produces as many steps as it needs.
"""

from __future__ import annotations

import numpy as np

from ...model.dynamics import DynamicsSnapshot
from ..config import ControllerConfig
from ..geometry.desired_cop import desired_cop
from ..geometry.support_polygon import soles_polygon


def needs_step(
    dynamics: DynamicsSnapshot,
    support_feet: tuple[str, ...],
    corners_in_sole: dict[str, np.ndarray],
    config: ControllerConfig,
    omega_radps: float,
    external_wrench: np.ndarray | None = None,
) -> bool:
    """Whether the trigger indicator lies outside the support polygon of ``support_feet``
    (``omega_radps``: the robot's ω; ``external_wrench``: the estimated disturbance still
    acting, or None)."""
    if not support_feet:
        return False
    trigger = desired_cop(
        dynamics.com_position_in_world_m,
        dynamics.centroidal_momentum,
        dynamics.mass_kg,
        config.indicators.trigger,
        omega_radps,
        external_wrench,
    )
    feet = dynamics.feet
    polygon = soles_polygon(
        [feet[f].position_in_world_m for f in support_feet],
        [feet[f].rotation_in_world for f in support_feet],
        [corners_in_sole[f] for f in support_feet],
    )
    return not polygon.contains(trigger)

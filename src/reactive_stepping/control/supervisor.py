"""The supervisor (paper Sec. III, Fig. 3): postural balance or a reactive step.

Stepping is triggered when the trigger indicator (d_l = d_k = 4) leaves the support polygon of
the feet in contact; after each touchdown the same test decides again, another step or postural
balance, so that a strong push produces as many steps as it needs.
"""

from __future__ import annotations

import numpy as np

from ..model.dynamics import DynamicsSnapshot
from .config import ControllerConfig
from .desired_cop import STANDARD_GRAVITY
from .support_polygon import SupportPolygon, soles_polygon


def needs_step(
    dynamics: DynamicsSnapshot,
    support_feet: tuple[str, ...],
    corners_in_sole: dict[str, np.ndarray],
    config: ControllerConfig,
    inner: SupportPolygon | None = None,
) -> bool:
    """Whether the trigger indicator lies outside the support polygon of ``support_feet``.

    ``inner``, a polygon known to lie inside that support polygon (the controller's, of the sole
    corners inset by the stage-1 CoP margin), saves building the support polygon while the
    trigger lies inside it (speed; the answer is the same).
    """
    if not support_feet:
        return False
    # The trigger CoP as two floats: desired_cop's arithmetic without its arrays (speed).
    rx, ry, rz = dynamics.com_position_in_world_m.tolist()
    lx, ly, _, kx, ky, _ = dynamics.centroidal_momentum.tolist()
    gains = config.indicators.trigger
    fz = dynamics.mass_kg * STANDARD_GRAVITY
    trigger = (
        rx + (gains.linear * rz * lx + gains.angular * ky) / fz,
        ry + (gains.linear * rz * ly - gains.angular * kx) / fz,
    )
    if inner is not None and inner.contains(trigger):
        return False
    feet = dynamics.feet
    polygon = soles_polygon(
        [feet[f].position_in_world_m for f in support_feet],
        [feet[f].rotation_in_world for f in support_feet],
        [np.ascontiguousarray(corners_in_sole[f], dtype=float) for f in support_feet],
    )
    return not polygon.contains(trigger)

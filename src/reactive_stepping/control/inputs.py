"""The momentum controller's inputs, exactly the paper's (Sec. II): ḣ_d, θ̈_d^u, T_d, v_d, and
which momentum to respect when both cannot be met.

Input generators (postural balance, the stepping phases) only ever build these values.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from functools import cached_property

import numpy as np


class RespectedMomentum(str, Enum):
    """Which momentum rate the admissible wrench keeps when ḣ_d is not admissible.

    LINEAR: postural behaviour, l̇ kept, k̇ given up (the body leans into the push).
    ANGULAR: stepping behaviour, k̇ kept (trunk upright) and the vertical force kept (height),
    the horizontal l̇ given up (the body travels with the push).
    """

    LINEAR = "linear"
    ANGULAR = "angular"


@dataclass(frozen=True)
class SwingFootTarget:
    """Desired swing-foot pose T_d and velocity v_d, world frame.

    Attributes:
        foot: name of the swing foot.
        position_in_world_m: desired sole-frame origin (3,).
        rotation_in_world: desired sole orientation (3, 3); identity in the paper.
        velocity_in_world: desired [linear; angular] velocity (6,); zero in the paper.
    """

    foot: str
    position_in_world_m: np.ndarray
    rotation_in_world: np.ndarray
    velocity_in_world: np.ndarray


@dataclass(frozen=True)
class MomentumInputs:
    """One tick's inputs to the momentum controller.

    Attributes:
        linear_momentum_rate_n: l̇_d (N), world frame.
        angular_momentum_rate_nm: k̇_d (N·m) about the CoM, world frame.
        upper_body_accelerations_radps2: θ̈_d^u, one per ``RobotDescription.upper_body_joints``.
        support_feet: feet that carry load this tick (held still, may push on the ground).
        swing: swing-foot target, or None in double support.
        respected: which momentum to keep when ḣ_d is not admissible.
    """

    linear_momentum_rate_n: np.ndarray
    angular_momentum_rate_nm: np.ndarray
    upper_body_accelerations_radps2: np.ndarray
    support_feet: tuple[str, ...]
    swing: SwingFootTarget | None
    respected: RespectedMomentum

    @cached_property
    def momentum_rate(self) -> np.ndarray:
        """ḣ_d = [l̇_d; k̇_d] (6,), computed once (read by stage 1, the checks and the record)."""
        return np.concatenate([self.linear_momentum_rate_n, self.angular_momentum_rate_nm])

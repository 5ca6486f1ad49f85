"""θ̈_d^u: the upper body holds its default pose (paper Sec. III: "maintains the default pose").

θ̈_d^u = K_p (θ_default − θ) − K_d θ̇      for the upper-body joints,

K_p and K_d in ω² and ω (``momentum.upper_body_kp_omega2`` / ``upper_body_kd_omega``).
"""

from __future__ import annotations

import numpy as np

from ...model.dynamics import DynamicsSnapshot, RobotModel
from ..config import MomentumControllerConfig


class UpperBodyPose:
    """PD toward the default upper-body pose, as desired joint accelerations."""

    def __init__(self, model: RobotModel, config: MomentumControllerConfig) -> None:
        self._v_index = model.velocity_indices(model.description.upper_body_joints)
        self._q_index = self._v_index + 1  # free flyer: nq = nv + 1, joints shifted by one
        self._default = model.default_joint_positions()[self._v_index - 6]
        self.config = config
        omega = model.sizes.natural_frequency_radps
        #: (K_p, K_d) in s⁻², s⁻¹.
        self.gains = (
            config.upper_body_kp_omega2 * omega * omega,
            config.upper_body_kd_omega * omega,
        )

    def accelerations(self, dynamics: DynamicsSnapshot) -> np.ndarray:
        q = dynamics.q[self._q_index]
        v = dynamics.v[self._v_index]
        kp, kd = self.gains
        return kp * (self._default - q) - kd * v

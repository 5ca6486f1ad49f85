"""θ̈_d^u: the upper body holds its default pose (paper Sec. III: "maintains the default pose").

θ̈_d^u = K_p (θ_default − θ) − K_d θ̇      for the upper-body joints.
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

    def accelerations(self, dynamics: DynamicsSnapshot) -> np.ndarray:
        q = dynamics.q[self._q_index]
        v = dynamics.v[self._v_index]
        return self.config.upper_body_kp * (self._default - q) - self.config.upper_body_kd * v

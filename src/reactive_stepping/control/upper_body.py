"""θ̈_d^u: the upper body holds its default pose (paper Sec. III: "maintains the default pose").

θ̈_d^u = K_p (θ_default − θ) − K_d θ̇      for the upper-body joints.
"""

from __future__ import annotations

import numpy as np

from .. import jit
from ..model.dynamics import DynamicsSnapshot, RobotModel
from . import kernels
from .config import MomentumControllerConfig


class UpperBodyPose:
    """PD toward the default upper-body pose, as desired joint accelerations."""

    def __init__(self, model: RobotModel, config: MomentumControllerConfig) -> None:
        joints = model.description.upper_body_joints
        self._v_index = model.velocity_indices(joints)
        self._q_index = self._v_index + 1  # free flyer: nq = nv + 1, joints shifted by one
        defaults = model.default_joint_positions()
        self._default = defaults[self._v_index - 6]
        self.config = config
        # Consecutive joints (the usual MJCF layout): slices instead of index arrays (speed).
        first = int(self._v_index[0]) if self._v_index.size else 0
        consecutive = bool(
            np.array_equal(self._v_index, np.arange(first, first + self._v_index.size))
        )
        self._v_slice = slice(first, first + self._v_index.size) if consecutive else None
        self._default = np.ascontiguousarray(self._default, dtype=float)

    def accelerations(self, dynamics: DynamicsSnapshot) -> np.ndarray:
        if self._v_slice is not None and _USE_KERNELS:
            return kernels.k_upper_body_pd(
                dynamics.q,
                dynamics.v,
                self._v_slice.start,
                self._default,
                float(self.config.upper_body_kp),
                float(self.config.upper_body_kd),
            )
        if self._v_slice is not None:
            v_slice = self._v_slice
            q = dynamics.q[v_slice.start + 1 : v_slice.stop + 1]
            v = dynamics.v[v_slice]
        else:
            q = dynamics.q[self._q_index]
            v = dynamics.v[self._v_index]
        return self.config.upper_body_kp * (self._default - q) - self.config.upper_body_kd * v


#: Whether the upper-body PD uses its compiled kernel (:mod:`.kernels`;
#: ``REACTIVE_STEPPING_JIT=0``: NumPy).
_USE_KERNELS = jit.ENABLED

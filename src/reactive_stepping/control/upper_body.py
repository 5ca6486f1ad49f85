"""θ̈_d^u: the upper body holds its default pose (paper Sec. III: "maintains the default pose").

θ̈_d^u = K_p (θ_default − θ) − K_d θ̇      for the upper-body joints.
"""

from __future__ import annotations

import os

import numpy as np

from ..model.dynamics import DynamicsSnapshot, RobotModel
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
            return _k_pd(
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


# One compiled call instead of four small NumPy operations (speed; the same operations, so the
# same result bit for bit). ``REACTIVE_STEPPING_JIT=0``: the NumPy form above.
try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency
    numba = None  # type: ignore[assignment]

_USE_KERNELS = numba is not None and os.environ.get("REACTIVE_STEPPING_JIT", "1") != "0"

if _USE_KERNELS:

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def _k_pd(  # pragma: no cover - compiled
        q: np.ndarray, v: np.ndarray, first: int, default: np.ndarray, kp: float, kd: float
    ) -> np.ndarray:
        """kp (default − q[first + 1 :]) − kd v[first :], over ``default.size`` joints."""
        out = np.empty(default.shape[0])
        for i in range(default.shape[0]):
            out[i] = kp * (default[i] - q[first + 1 + i]) - kd * v[first + i]
        return out

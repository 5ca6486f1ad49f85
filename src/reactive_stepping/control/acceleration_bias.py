"""How far the joints' realised accelerations run from the planned ones: a low-passed bias.

The momentum controller plans v̇ with a model that leaves things out (a push on some body, a
sole rocking on a soft contact, an impact): the torques it sends give other accelerations. Per
joint, with θ̇_k the velocity read at tick k and θ̈*_{k−1} the acceleration planned at the tick
before,

    e_k = (θ̇_k − θ̇_{k−1}) / (t_k − t_{k−1}) − θ̈*_{k−1},
    b_k = b_{k−1} + (e_k − b_{k−1}) · Δt / (T + Δt),

a first-order low-pass of the error with time constant T (``momentum.joint_limit_bias_time_
constant_s``). The joint-position limit (momentum/limits/joint_position.py) plans θ̈* + b within
its bounds, so that a steady bias (Talos's shoulder ran 22-25 rad/s² toward its stop beyond the
plan all through a push) does not carry a joint past its margin: without it, a bias b leaves the
velocity bound missed by b · T_a. It starts at zero, and a tick without a plan (a fall-back)
restarts it.

It can be kept for some joints only (``joints``; zero for the others): the legs' gap is mostly
the supporting soles' contact chatter (RMS 50-150 rad/s² at the ankles, of either sign from tick
to tick), which no bound should follow; the arms', waist's and neck's is the push and the
touchdown carried up the body, steady over tens of milliseconds
(``momentum.joint_limit_bias_upper_body_only``, docs/stepping-robustness.md).
"""

from __future__ import annotations

import numpy as np


class AccelerationBias:
    """b (module docstring), one value per joint; ``time_constant_s`` T > 0; ``joints``: the
    indices (into the joint vector) b is kept for, None for all (zero for the others)."""

    def __init__(self, time_constant_s: float, joints: np.ndarray | None = None) -> None:
        self.time_constant_s = float(time_constant_s)
        self.joints = None if joints is None else np.asarray(joints, dtype=np.intp)
        self.reset()

    def reset(self) -> None:
        """Forget the past: b = 0 and no previous tick."""
        self.bias: np.ndarray | None = None
        self._previous: tuple[float, np.ndarray, np.ndarray] | None = None

    def update(self, time_s: float, joint_velocities_radps: np.ndarray) -> np.ndarray | None:
        """b after this tick's velocity reading (None before a first planned tick)."""
        previous = self._previous
        if previous is None:
            return self.bias
        t0, velocity0, planned0 = previous
        dt = time_s - t0
        if dt <= 0.0:
            return self.bias
        error = (joint_velocities_radps - velocity0) / dt - planned0
        if self.joints is not None:
            kept = np.zeros_like(error)
            kept[self.joints] = error[self.joints]
            error = kept
        if self.bias is None:
            self.bias = np.zeros_like(error)
        self.bias += (error - self.bias) * (dt / (self.time_constant_s + dt))
        return self.bias

    def planned(
        self, time_s: float, joint_velocities_radps: np.ndarray, accelerations: np.ndarray | None
    ) -> None:
        """Record this tick's reading and plan (None: no plan, the estimate restarts)."""
        if accelerations is None or not np.isfinite(accelerations).all():
            self.reset()
            return
        self._previous = (float(time_s), joint_velocities_radps.copy(), accelerations.copy())

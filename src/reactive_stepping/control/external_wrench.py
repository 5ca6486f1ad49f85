"""An estimate of the external wrench on the robot (a push, a box), from its momentum and its
foot force/torque sensors: a first-order momentum observer (after De Luca's generalised-momentum
observer, on the centroidal momentum).

The centroidal momentum h = [l; k] (about the CoM, world axes) obeys

    ḣ = w_c + [m g; 0] + w_e,     w_c = Σ_feet [f_i; τ_i + (p_i − r) × f_i],

with w_c the soles' measured reactions moved to the CoM (f_i, τ_i about the sole-frame origin
p_i) and w_e the wrench of everything else: the disturbance. The observer

    ŵ(t) = (1/T) ( h(t) − h(0) − ∫₀ᵗ (w_c + [m g; 0] + ŵ) dt )

obeys dŵ/dt = (w_e − ŵ) / T: ŵ is w_e low-passed with time constant T, without differentiating
any measurement. It starts at zero (a robot at rest with no disturbance), and it sees whatever
the model leaves out as a disturbance too (a wrong mass shows as a vertical force; a hand or a
knee on the ground as a push).

What it is for (the indicators of :mod:`..geometry.desired_cop`): a push that keeps pushing
needs the CoP held farther out than the momenta alone say. Holding the momenta steady against
w_e = [f; τ] takes the CoP farther by the external wrench's moment about the ground point
under the CoM, over the weight: Δp_x = (r_z f_x + τ_y) / (m g), Δp_y = (r_z f_y − τ_x) / (m g)
(for a horizontal force f applied at height z_a, r_z f + τ = z_a f: the push's own ground
moment). The desired-CoP indicators add it (``indicators.external_wrench``), so that a long push
triggers its step when holding it would need a CoP outside the feet, and the step lands where
the push can be held.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.dynamics import STANDARD_GRAVITY, DynamicsSnapshot
from ..model.state import FootSensing


class ExternalWrenchObserver:
    """ŵ (module docstring), updated once per control tick; ``time_constant_s`` T > 0.

    :meth:`expected` is what the indicators hold: ŵ scaled by how much of it the pendulum will
    still feel, 1 − e^{−ω τ}, for a push expected to last τ more seconds, taken as long as it has
    lasted so far (the push began when |f̂_xy| rose above ``onset_fraction`` of the weight; below
    it, nothing is held)."""

    def __init__(self, time_constant_s: float, onset_fraction: float = 0.05) -> None:
        self.time_constant_s = float(time_constant_s)
        self.onset_fraction = float(onset_fraction)
        self.reset()

    def reset(self) -> None:
        """Forget the past: the next update starts from ŵ = 0."""
        self._h0: np.ndarray | None = None
        self._integral = np.zeros(6)
        self._previous_time_s = -math.inf
        self._previous_rate = np.zeros(6)
        self.estimate = np.zeros(6)
        self._onset_s: float | None = None

    def update(
        self, time_s: float, dynamics: DynamicsSnapshot, feet: dict[str, FootSensing]
    ) -> np.ndarray:
        """ŵ (6,) = [f; τ about the CoM], world axes, after this tick's measurement."""
        h = dynamics.centroidal_momentum
        if self._h0 is None:
            self._h0 = h.copy()
        else:
            dt = time_s - self._previous_time_s
            if dt > 0.0:
                self._integral += self._previous_rate * dt  # rectangle rule, the past tick's
        self._previous_time_s = time_s
        self.estimate = (h - self._h0 - self._integral) / self.time_constant_s
        rate = contact_wrench_about_com(dynamics, feet)
        rate[2] -= dynamics.mass_kg * STANDARD_GRAVITY
        self._previous_rate = rate + self.estimate
        threshold = self.onset_fraction * dynamics.mass_kg * STANDARD_GRAVITY
        if math.hypot(self.estimate[0], self.estimate[1]) < threshold:
            self._onset_s = None
        elif self._onset_s is None:
            self._onset_s = time_s
        return self.estimate

    def expected(self, time_s: float, com_height_m: float) -> np.ndarray:
        """The part of ŵ the pendulum (ω = √(g / z), z the CoM height) is still expected to
        feel: ŵ (1 − e^{−ω τ}), τ the time since the push began (class docstring)."""
        if self._onset_s is None:
            return np.zeros(6)
        omega = math.sqrt(STANDARD_GRAVITY / com_height_m)
        return self.estimate * (1.0 - math.exp(-omega * (time_s - self._onset_s)))


def contact_wrench_about_com(
    dynamics: DynamicsSnapshot, feet: dict[str, FootSensing]
) -> np.ndarray:
    """Σ_feet [f_i; τ_i + (p_i − r) × f_i] (6,): the soles' measured reactions at the CoM."""
    r = dynamics.com_position_in_world_m
    total = np.zeros(6)
    for name, reading in feet.items():
        f = reading.force_in_world_n
        # (p_i − r) × f_i from floats: what np.cross computes, bit for bit, without its ~25 µs
        # of overhead per call (speed: the two calls were about 5 % of the tick).
        ax, ay, az = (dynamics.feet[name].position_in_world_m - r).tolist()
        fx, fy, fz = f.tolist()
        total[:3] += f
        total[3:] += reading.torque_at_sole_in_world_nm + np.array(
            [ay * fz - az * fy, az * fx - ax * fz, ax * fy - ay * fx]
        )
    return total

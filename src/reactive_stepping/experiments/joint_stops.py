"""What the simulator says about the joint and torque limits during a run, as a step hook.

Read from the physics, not from the controller's plan: a joint is *at its stop* on a tick when
the simulator has an active joint-limit constraint on it (MuJoCo's ``efc`` rows of type
``mjCNSTR_LIMIT_JOINT``), and the torque ratio is max_j |τ_j| / τ_max,j over the motors'
applied torques. Issues 12 and 14 ask for at most 1 % of the ticks at a stop, an applied ratio
≤ 1 and no torque clipped by more than 1 % of its limit: that last one is the controller's, from
its records (:func:`.metrics.max_commanded_torque_ratio` ≤ 1.01).

Usage::

    counter = JointStopCounter()
    run_scenario(scenario, hooks=[counter])
    counter.fraction_at_stop, counter.ticks_at_stop_by_joint, counter.max_torque_ratio
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(repr=False)
class JointStopCounter:
    """Counts the ticks with some joint at its stop, per joint, and the largest |τ|/τ_max."""

    ticks: int = 0
    ticks_at_stop: int = 0
    ticks_at_stop_by_joint: dict[str, int] = field(default_factory=dict)
    max_torque_ratio: float = 0.0

    def on_step(self, sim: Any, record: Any) -> None:
        self.ticks += 1
        joints = sim.joints_at_limit()
        if joints:
            self.ticks_at_stop += 1
            for name in joints:
                self.ticks_at_stop_by_joint[name] = self.ticks_at_stop_by_joint.get(name, 0) + 1
        limits_nm = sim.description.torque_limits_nm
        names = sim.description.joint_names
        applied_nm = sim.actuator_torques_nm()
        self.max_torque_ratio = max(
            self.max_torque_ratio,
            max(abs(t) / limits_nm[n] for t, n in zip(applied_nm, names, strict=True)),
        )

    @property
    def fraction_at_stop(self) -> float:
        """Share of the ticks with at least one joint at its stop (0 before the first tick)."""
        return self.ticks_at_stop / self.ticks if self.ticks else 0.0

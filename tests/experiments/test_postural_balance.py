"""Issue 2 acceptance, in the real closed loop (MuJoCo + the postural balance controller).

- Standing still for 10 s: the CoM drifts less than 1 cm horizontally, no sole slips more than
  1 mm while in contact, every torque stays within its motor limit (no clipping needed).
- A 50 N × 0.5 s push from any of eight directions is absorbed in place: both feet touch the
  ground throughout (ground truth from the simulator) and the robot ends still (``survived``;
  ``recovered``, upright again, once the posture fix of issue 13 lands).
- The paper's forward push (170 N × 0.5 s, Δv = 1.52 m/s) is beyond postural balance: it falls.

Ground truth (sole positions, foot contacts, CoM) is read from the simulator through a step
hook, not from the controller's own estimates.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from reactive_stepping.experiments.closed_loop import RunOutcome, run_scenario
from reactive_stepping.experiments.metrics import max_torque_ratio, summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push
from reactive_stepping.sim.mujoco_backend import MujocoSimulation

STANDING_TIME_S = 10.0
MAX_COM_DRIFT_M = 0.01
MAX_SOLE_SLIP_M = 0.001

SMALL_PUSH_FORCE_N = 50.0
PUSH_DURATION_S = 0.5
PUSH_START_S = 0.5
#: Long enough to come back to rest after the push (survived needs < 0.05 m/s at the end).
SMALL_PUSH_RUN_S = 4.0
#: Postural balance is upright again within this long after a small push ends (issue 13).
SMALL_PUSH_SETTLE_MAX_S = 2.5
PAPER_PUSH_FORCE_N = 170.0


@dataclass(repr=False)
class GroundTruth:
    """Step hook recording what the simulator says after every physics step."""

    foot_names: tuple[str, ...] = ()
    sole_positions_m: list[np.ndarray] = field(default_factory=list)  # (n_feet, 3) per step
    feet_in_contact: list[np.ndarray] = field(default_factory=list)  # (n_feet,) per step
    com_m: list[np.ndarray] = field(default_factory=list)

    def on_step(self, sim: MujocoSimulation, record: object) -> None:
        if not self.foot_names:
            self.foot_names = sim.description.foot_names
        positions = sim.sole_positions_in_world_m()
        contact = sim.feet_in_contact()
        self.sole_positions_m.append(np.array([positions[f] for f in self.foot_names]))
        self.feet_in_contact.append(np.array([contact[f] for f in self.foot_names]))
        self.com_m.append(sim.com_position_in_world_m())

    def max_slip_m(self) -> float:
        """Largest horizontal sole displacement within one uninterrupted contact (per foot)."""
        positions = np.asarray(self.sole_positions_m)
        contact = np.asarray(self.feet_in_contact)
        worst = 0.0
        for i in range(len(self.foot_names)):
            anchor: np.ndarray | None = None
            for position, touching in zip(positions[:, i, :2], contact[:, i], strict=True):
                if not touching:
                    anchor = None
                    continue
                if anchor is None:
                    anchor = position
                worst = max(worst, float(np.linalg.norm(position - anchor)))
        return worst

    def max_com_drift_m(self) -> float:
        """Largest horizontal distance of the CoM from where it started."""
        com = np.asarray(self.com_m)[:, :2]
        return float(np.max(np.linalg.norm(com - com[0], axis=1)))

    def both_feet_always_down(self) -> bool:
        return bool(np.all(np.asarray(self.feet_in_contact)))

    def first_lift(self) -> str:
        """Where and when a foot first left the ground (for failure messages)."""
        contact = np.asarray(self.feet_in_contact)
        lost = np.argwhere(~contact)
        if lost.size == 0:
            return "never"
        tick, foot = lost[0]
        ticks_lost = int(np.sum(~contact[:, foot]))
        rise = np.asarray(self.sole_positions_m)[:, foot, 2]
        rise_mm = (rise.max() - rise[0]) * 1e3
        return (
            f"{self.foot_names[foot]} foot at tick {tick}, {ticks_lost} ticks off the ground, "
            f"its sole centre rising up to {rise_mm:.1f} mm"
        )


def simulate(scenario: Scenario) -> tuple[RunOutcome, GroundTruth]:
    truth = GroundTruth()
    outcome = run_scenario(scenario, hooks=[truth])
    return outcome, truth


def assert_torques_within_limits(outcome: RunOutcome) -> None:
    torques = outcome.log.array("torques_nm")
    assert np.all(np.isfinite(torques))
    assert max_torque_ratio(outcome) <= 1.0
    clipped = [r.time_s for r in outcome.log.records if r.saturated]
    assert not clipped, f"torques clipped at {len(clipped)} ticks, first at t = {clipped[0]:.3f} s"


def test_standing_still_for_ten_seconds():
    outcome, truth = simulate(Scenario(controller="postural", sim_time_s=STANDING_TIME_S))
    result = summary(outcome)
    assert not result["fell"]
    assert result["sim_time"] == pytest.approx(STANDING_TIME_S, abs=2e-3)
    assert truth.both_feet_always_down(), truth.first_lift()
    assert truth.max_com_drift_m() < MAX_COM_DRIFT_M, f"CoM drift {truth.max_com_drift_m():.4f} m"
    assert truth.max_slip_m() < MAX_SOLE_SLIP_M, f"sole slip {truth.max_slip_m() * 1e3:.2f} mm"
    assert_torques_within_limits(outcome)
    assert result["recovered"]
    assert result["steps"] == 0


@pytest.mark.parametrize(
    "direction_deg",
    [0, 45, 90, 135, 180, 225, 270, 315],
)
def test_postural_balance_absorbs_a_small_push_in_place(direction_deg):
    push = Push(SMALL_PUSH_FORCE_N, PUSH_DURATION_S, direction_deg, PUSH_START_S)
    outcome, truth = simulate(
        Scenario(controller="postural", sim_time_s=SMALL_PUSH_RUN_S, pushes=(push,))
    )
    result = summary(outcome)
    assert not result["fell"]
    assert truth.both_feet_always_down(), f"a foot lifted: {truth.first_lift()}"
    assert result["steps"] == 0
    assert result["recovered"], result["recovery_checks"]
    assert result["final_trunk_tilt_deg"] <= 5.0
    assert result["settle_time_s"] is not None
    assert result["settle_time_s"] <= SMALL_PUSH_SETTLE_MAX_S, result["settle_time_s"]
    assert np.all(np.isfinite(outcome.log.array("torques_nm")))
    assert max_torque_ratio(outcome) <= 1.0


def test_postural_balance_falls_on_the_paper_push():
    push = Push(PAPER_PUSH_FORCE_N, PUSH_DURATION_S, 0.0, PUSH_START_S)
    outcome, _ = simulate(Scenario(controller="postural", sim_time_s=3.0, pushes=(push,)))
    result = summary(outcome)
    assert result["fell"]
    assert not result["recovered"]
    assert result["fall_time"] is not None and result["fall_time"] > PUSH_START_S
    assert result["delta_v"] == pytest.approx(PAPER_PUSH_FORCE_N * PUSH_DURATION_S / 56.0, rel=1e-3)

"""Metrics of a run: fell / recovered, steps, CoP and torque checks, the JSON summary.

Definitions (DESIGN.md §1): *fell* — the pelvis below 50 % of its standing height or any geometry
other than the soles on the ground (decided by the simulator); *recovered* — not fallen, and at the
end the CoM speed is under 0.05 m/s with both feet in contact.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from ..control.behaviors.stepping import Phase
from .closed_loop import RunOutcome

RECOVERED_COM_SPEED_MPS = 0.05
COP_CHECK_MIN_FORCE_N = 50.0
COP_CHECK_MAX_TILT_DEG = 5.0
COP_CHECK_SETTLE_TICKS = 20  # 20 ms at 1 kHz


@dataclass(frozen=True)
class StepEvent:
    """One completed step."""

    liftoff_time_s: float
    touchdown_time_s: float
    swing_foot: str
    liftoff_position_m: list[float]
    touchdown_position_m: list[float]
    length_m: float


def extract_steps(outcome: RunOutcome) -> list[StepEvent]:
    """Steps from the controller's phase timeline: lift-off at LIFTING entry, end at touchdown."""
    steps: list[StepEvent] = []
    liftoff: tuple[float, str, np.ndarray] | None = None
    previous = Phase.POSTURAL
    for record in outcome.log.records:
        # A touchdown ends the step in progress first: the next step may start (and even be
        # lifting already) on the same tick.
        if record.touchdown and liftoff is not None:
            t0, foot, p0 = liftoff
            p1 = record.foot_positions_m[foot]
            steps.append(
                StepEvent(
                    liftoff_time_s=t0,
                    touchdown_time_s=record.time_s,
                    swing_foot=foot,
                    liftoff_position_m=[float(x) for x in p0],
                    touchdown_position_m=[float(x) for x in p1],
                    length_m=float(np.linalg.norm((p1 - p0)[:2])),
                )
            )
            liftoff = None
            previous = Phase.POSTURAL
        if record.phase is Phase.LIFTING and previous is not Phase.LIFTING and record.swing_foot:
            liftoff = (record.time_s, record.swing_foot, record.foot_positions_m[record.swing_foot])
        previous = record.phase
    return steps


def phase_timeline(outcome: RunOutcome) -> list[dict[str, Any]]:
    """Consecutive phase intervals: [{"phase", "start", "end", "swing_foot"}]."""
    out: list[dict[str, Any]] = []
    for record in outcome.log.records:
        key = (record.phase.value, record.swing_foot)
        if out and (out[-1]["phase"], out[-1]["swing_foot"]) == key:
            out[-1]["end"] = record.time_s
        else:
            out.append(
                {
                    "phase": key[0],
                    "swing_foot": key[1],
                    "start": record.time_s,
                    "end": record.time_s,
                }
            )
    return out


def cop_violation_m(outcome: RunOutcome) -> float:
    """Largest distance of a measured foot CoP outside its sole (0 if always inside).

    Counted while the foot lies flat (sole within 5° of level) and has carried at least 50 N for
    the last 20 ms: the CoP from the F/T reading, p = o + (−τ_y, τ_x) / f_z, is the sole's CoP
    only for a flat sole resting on the ground; for a tilted foot it is the force line's
    crossing of the horizontal plane through the sole origin, and in the first milliseconds of
    a touchdown the sensor also feels the sole plate's deceleration. Ticks when the sole also
    touches something other than the floor (a thrown box lying there, the other foot) are left
    out, with the 20 ms after such a contact: the sensor then reads that force too.
    """
    log = outcome.log
    worst = 0.0
    forces = log.array("foot_normal_force_n")
    cops = log.array("measured_cop_m")
    for i, name in enumerate(log.foot_names):
        half_l, half_w = outcome.sole_half_sizes_m[name]
        rotations = np.array([r.foot_rotations[name] for r in log.records])
        flat = rotations[:, 2, 2] >= np.cos(np.radians(COP_CHECK_MAX_TILT_DEG))
        loaded = forces[:, i] >= COP_CHECK_MIN_FORCE_N
        window = COP_CHECK_SETTLE_TICKS
        settled = np.convolve(loaded.astype(int), np.ones(window, dtype=int), "full")[: len(loaded)]
        counted = (settled >= window) & flat
        if log.soles_touching_objects:
            # ... and for the settle window after such a contact (it flickers on and off).
            touching = log.array("soles_touching_objects")[:, i].astype(int)
            recent = np.convolve(touching, np.ones(window, dtype=int), "full")[: len(touching)]
            counted &= recent == 0
        if not np.any(counted):
            continue
        positions = np.array([r.foot_positions_m[name] for r in log.records])[counted]
        offset = cops[counted, i] - positions
        local = np.einsum("nji,nj->ni", rotations[counted], offset)[:, :2]  # Rᵀ (p − o)
        excess = np.maximum(np.abs(local) - np.array([half_l, half_w]), 0.0)
        worst = max(worst, float(np.max(np.linalg.norm(excess, axis=1))))
    return worst


def max_torque_ratio(outcome: RunOutcome) -> float:
    """max_t max_j |τ_j| / τ_max,j (≤ 1 means within limits)."""
    torques = outcome.log.array("torques_nm")
    return float(np.max(np.abs(torques) / outcome.torque_limits_nm)) if torques.size else 0.0


def recovered(outcome: RunOutcome) -> bool:
    if outcome.fell or not outcome.log.records:
        return False
    final = outcome.log.records[-1]
    both_down = bool(np.all(outcome.log.feet_in_contact[-1]))
    return both_down and float(np.linalg.norm(final.com_velocity_mps)) < RECOVERED_COM_SPEED_MPS


def summary(outcome: RunOutcome) -> dict[str, Any]:
    """The JSON summary of a run (the CLI's ``--json`` output)."""
    scenario = outcome.scenario
    log = outcome.log
    steps = extract_steps(outcome)
    com_velocity = log.record_array("com_velocity_mps")
    impulse = float(sum(p.impulse_ns for p in scenario.pushes))
    torques = log.array("torques_nm")
    times = np.array([[r.stage_times_us.get(k, 0.0) for k in ("total",)] for r in log.records])
    return {
        "robot": scenario.robot,
        "controller": scenario.controller,
        "fell": outcome.fell,
        "fall_time": outcome.fall_time_s,
        "fall_reason": outcome.fall_reason,
        "recovered": recovered(outcome),
        "steps": len(steps),
        "step_lengths": [s.length_m for s in steps],
        "step_events": [asdict(s) for s in steps],
        "phase_timeline": phase_timeline(outcome),
        "swing_collisions": len(log.leg_collisions),
        "swing_collision_events": [
            {"time": t, "geoms": list(pair)} for t, pair in log.leg_collisions[:50]
        ],
        "pushes": [
            {
                "force": p.force_n,
                "duration": p.duration_s,
                "direction": p.direction_deg,
                "start": p.start_s,
                "body": p.body,
                "impulse": p.impulse_ns,
                "delta_v": p.impulse_ns / outcome.total_mass_kg,
            }
            for p in scenario.pushes
        ],
        "boxes": len(scenario.boxes),
        "impulse": impulse,
        "delta_v": impulse / outcome.total_mass_kg,
        "total_mass": outcome.total_mass_kg,
        "max_com_speed": float(np.max(np.linalg.norm(com_velocity, axis=1)))
        if len(com_velocity)
        else 0.0,
        "final_com_speed": float(np.linalg.norm(com_velocity[-1])) if len(com_velocity) else 0.0,
        "max_cop_outside_sole": cop_violation_m(outcome),
        "max_torque_ratio": max_torque_ratio(outcome),
        "torques_finite": bool(np.all(np.isfinite(torques))),
        "sim_time": log.time_s[-1] if log.time_s else 0.0,
        "wall_time": outcome.wall_time_s,
        "real_time_factor": (log.time_s[-1] / outcome.wall_time_s)
        if log.time_s and outcome.wall_time_s > 0
        else 0.0,
        "controller_tick_us_median": float(np.median(times)) if len(times) else 0.0,
    }

"""The recovery criterion, the settle time and the foot events, on crafted run logs.

A crafted run is a robot standing still and upright (every condition of the criterion met at
every tick); each test changes what it is about and checks the verdict. Runs last 3 s at 1 kHz;
a crafted push ends at 1.0 s.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from reactive_stepping.control.behaviors.stepping import Phase
from reactive_stepping.control.config import ControllerConfig
from reactive_stepping.control.controller import ControlRecord
from reactive_stepping.experiments import metrics
from reactive_stepping.experiments.closed_loop import RunLog, RunOutcome, tilt_from_quaternions_rad
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import BoxThrow, Push

DT_S = 1e-3
RUN_S = 3.0
N_TICKS = round(RUN_S / DT_S)
MASS_KG = 56.0
STANDING_COM_Z_M = 0.8
FEET = ("left", "right")
FOOT_Y_M = {"left": 0.1, "right": -0.1}
PUSH = Push(100.0, 0.5, 0.0, 0.5)  # ends at 1.0 s


def _record(time_s: float, phase: Phase = Phase.POSTURAL) -> ControlRecord:
    return ControlRecord(
        time_s=time_s,
        phase=phase,
        support_feet=FEET,
        swing_foot=None,
        contacts=dict.fromkeys(FEET, True),
        com_position_m=np.array([0.0, 0.0, STANDING_COM_Z_M]),
        com_velocity_mps=np.zeros(3),
        foot_positions_m={f: np.array([0.0, FOOT_Y_M[f], 0.0]) for f in FEET},
        foot_rotations={f: np.eye(3) for f in FEET},
        trigger_cop_m=np.zeros(3),
        lift_cop_m=np.zeros(3),
        target_cop_m=np.zeros(3),
        external_wrench=None,
        cop_m=np.zeros(3),
        foot_cops_m={},
        target_step_m=None,
        swing_target_m=None,
        avoided=False,
        touchdown=False,
        desired_momentum_rate=np.zeros(6),
        admissible_momentum_rate=np.zeros(6),
        stage_times_us={"total": 100.0},
        saturated=False,
        torque_ratio=0.0,
        relaxed=(),
        fallback=False,
    )


def standing_outcome(
    scenario: Scenario | None = None, n_ticks: int = N_TICKS, fell: bool = False
) -> RunOutcome:
    """A run in which the robot stands upright and still throughout."""
    log = RunLog(foot_names=FEET)
    weight_share = MASS_KG * 9.81 / 2
    for i in range(n_ticks):
        log.time_s.append(round((i + 1) * DT_S, 9))
        log.records.append(_record(round(i * DT_S, 9)))
        log.torques_nm.append(np.zeros(2))
        log.measured_cop_m.append(np.array([[0.0, FOOT_Y_M[f], 0.0] for f in FEET]))
        log.foot_normal_force_n.append(np.full(2, weight_share))
        log.feet_in_contact.append(np.array([True, True]))
        log.soles_touching_objects.append(np.array([False, False]))
        log.push_force_n.append(np.zeros(3))
        log.pelvis_height_m.append(0.9)
    log.trunk_tilt_rad = np.zeros(n_ticks)
    log.pelvis_tilt_rad = np.zeros(n_ticks)
    log.upper_body_pose_error_rad = np.zeros(n_ticks)
    log.standing_com_height_m = STANDING_COM_Z_M
    return RunOutcome(
        scenario=scenario or Scenario(controller="postural", sim_time_s=RUN_S, pushes=(PUSH,)),
        log=log,
        fell=fell,
        fall_time_s=1.5 if fell else None,
        fall_reason="crafted" if fell else None,
        total_mass_kg=MASS_KG,
        torque_limits_nm=np.ones(2),
        sole_half_sizes_m=dict.fromkeys(FEET, (0.11, 0.055)),
        wall_time_s=1.0,
        controller_config=ControllerConfig(),
    )


def tick(time_s: float) -> int:
    """Index of the log tick at ``time_s`` (log times are (i + 1) · dt)."""
    return round(time_s / DT_S) - 1


def set_records(outcome: RunOutcome, ticks: slice, **changes: Any) -> None:
    records = outcome.log.records
    for i in range(*ticks.indices(len(records))):
        records[i] = replace(records[i], **changes)


def set_foot(outcome: RunOutcome, foot: str, ticks: slice, position_m: np.ndarray) -> None:
    """Move ``foot`` to ``position_m`` over ``ticks`` (and keep it there after)."""
    records = outcome.log.records
    start = ticks.indices(len(records))[0]
    for i in range(start, len(records)):
        positions = dict(records[i].foot_positions_m)
        positions[foot] = np.asarray(position_m, dtype=float)
        records[i] = replace(records[i], foot_positions_m=positions)


def lift(outcome: RunOutcome, foot: str, t0_s: float, t1_s: float) -> None:
    """``foot`` off the ground (simulator contact, no force) over [t0, t1)."""
    k = FEET.index(foot)
    for i in range(tick(t0_s), tick(t1_s)):
        outcome.log.feet_in_contact[i] = outcome.log.feet_in_contact[i].copy()
        outcome.log.feet_in_contact[i][k] = False
        outcome.log.foot_normal_force_n[i] = outcome.log.foot_normal_force_n[i].copy()
        outcome.log.foot_normal_force_n[i][k] = 0.0


# ----------------------------------------------------------------------------- criterion
def test_standing_upright_and_still_is_recovered() -> None:
    outcome = standing_outcome()
    result = metrics.recovery(outcome)
    assert result.recovered
    assert metrics.recovered(outcome)
    assert metrics.survived(outcome)
    assert all(result.checks.values())
    assert set(result.checks) == set(metrics.RECOVERY_CONDITIONS)
    assert result.settle_time_s == 0.0  # upright throughout, so from the push's end on
    assert result.final_trunk_tilt_deg == 0.0
    assert result.com_height_error == 0.0


def _violate(outcome: RunOutcome, condition: str, ticks: slice) -> None:
    """Make one condition of the criterion fail over ``ticks`` (everything else unchanged)."""
    log = outcome.log
    over = range(*ticks.indices(len(log.records)))
    if condition == "com_speed":
        set_records(outcome, ticks, com_velocity_mps=np.array([0.04, 0.04, 0.0]))  # 0.057 m/s
    elif condition == "foot_contact":
        for i in over:
            log.feet_in_contact[i] = np.array([True, False])
    elif condition == "foot_unloaded":
        for i in over:  # on the ground, 5 % of the weight
            log.foot_normal_force_n[i] = np.array([0.95, 0.05]) * MASS_KG * 9.81
    elif condition == "foot_not_level":
        tilted = Rotation.from_euler("y", 3.5, degrees=True).as_matrix()
        set_records(outcome, ticks, foot_rotations={"left": np.eye(3), "right": tilted})
    elif condition == "trunk_tilt":
        log.trunk_tilt_rad[ticks] = math.radians(5.5)
    elif condition == "pelvis_tilt":
        log.pelvis_tilt_rad[ticks] = math.radians(5.5)
    elif condition == "upper_body_pose":
        log.upper_body_pose_error_rad[ticks] = math.radians(10.5)
    elif condition == "com_low":
        set_records(outcome, ticks, com_position_m=np.array([0.0, 0.0, 0.94 * STANDING_COM_Z_M]))
    elif condition == "com_high":
        set_records(outcome, ticks, com_position_m=np.array([0.0, 0.0, 1.06 * STANDING_COM_Z_M]))
    else:  # pragma: no cover
        raise AssertionError(condition)


#: condition violated -> the check that must fail
VIOLATIONS = {
    "com_speed": "com_at_rest",
    "foot_contact": "soles_down_loaded_level",
    "foot_unloaded": "soles_down_loaded_level",
    "foot_not_level": "soles_down_loaded_level",
    "trunk_tilt": "trunk_upright",
    "pelvis_tilt": "pelvis_upright",
    "upper_body_pose": "upper_body_pose",
    "com_low": "com_height",
    "com_high": "com_height",
}


@pytest.mark.parametrize("condition", sorted(VIOLATIONS))
@pytest.mark.parametrize("where", ["whole window", "one tick", "first tick of the window"])
def test_each_condition_violated_in_the_last_half_second_is_not_recovered(
    condition: str, where: str
) -> None:
    outcome = standing_outcome()
    ticks = {
        "whole window": slice(tick(RUN_S - 0.5) + 1, None),
        "one tick": slice(tick(2.8), tick(2.8) + 1),
        "first tick of the window": slice(tick(RUN_S - 0.5) + 1, tick(RUN_S - 0.5) + 2),
    }[where]
    _violate(outcome, condition, ticks)
    result = metrics.recovery(outcome)
    assert not result.recovered
    assert result.settle_time_s is None
    failed = {c for c, ok in result.checks.items() if not ok}
    assert failed == {VIOLATIONS[condition]}
    assert metrics.summary(outcome)["recovered"] is False


@pytest.mark.parametrize("condition", sorted(VIOLATIONS))
def test_a_violation_before_the_window_only_delays_the_settle_time(condition: str) -> None:
    outcome = standing_outcome()
    _violate(outcome, condition, slice(tick(1.0), tick(2.2) + 1))  # through 2.2 s
    result = metrics.recovery(outcome)
    assert result.recovered
    # upright for good from 2.201 s; the push ended at 1.0 s
    assert result.settle_time_s == pytest.approx(1.201, abs=1e-9)


def test_the_window_is_the_last_half_second_exactly() -> None:
    outcome = standing_outcome()
    last_outside = tick(RUN_S - 0.5)  # the tick at 2.5 s: 0.5 s before the end, not in the window
    outcome.log.trunk_tilt_rad[last_outside] = math.radians(30.0)
    result = metrics.recovery(outcome)
    assert result.recovered
    assert result.settle_time_s == pytest.approx(RUN_S - 0.5 + DT_S - PUSH.end_s, abs=1e-9)


def test_just_inside_every_bound_is_recovered() -> None:
    outcome = standing_outcome()
    log = outcome.log
    everything = slice(None)
    set_records(
        outcome,
        everything,
        com_velocity_mps=np.array([0.035, 0.035, 0.3]),  # 0.0495 m/s horizontally
        com_position_m=np.array([0.0, 0.0, 0.951 * STANDING_COM_Z_M]),
        foot_rotations={f: Rotation.from_euler("x", 2.9, degrees=True).as_matrix() for f in FEET},
    )
    for i in range(len(log.records)):
        log.foot_normal_force_n[i] = np.array([0.89, 0.11]) * MASS_KG * 9.81
    log.trunk_tilt_rad[:] = math.radians(4.9)
    log.pelvis_tilt_rad[:] = math.radians(4.9)
    log.upper_body_pose_error_rad[:] = math.radians(9.9)
    result = metrics.recovery(outcome)
    assert result.recovered, result.checks
    assert result.final_trunk_tilt_deg == pytest.approx(4.9)
    assert result.final_pelvis_tilt_deg == pytest.approx(4.9)
    assert result.upper_body_pose_error_deg == pytest.approx(9.9)
    assert result.com_height_error == pytest.approx(-0.049)


def test_a_fall_is_never_recovered() -> None:
    outcome = standing_outcome(fell=True)
    assert not metrics.recovery(outcome).recovered
    assert not metrics.survived(outcome)


def test_a_run_shorter_than_the_window_is_not_recovered() -> None:
    outcome = standing_outcome(Scenario(controller="postural", sim_time_s=0.4), n_ticks=400)
    result = metrics.recovery(outcome)
    assert not result.recovered
    assert result.settle_time_s is None
    assert metrics.recovery(standing_outcome(n_ticks=500)).recovered  # exactly the window
    summary = metrics.summary(outcome)
    assert summary["recovered"] is False  # a plain bool (JSON), not numpy's
    json.dumps(summary, allow_nan=False)


def test_settle_time_from_the_end_of_the_push() -> None:
    outcome = standing_outcome()
    outcome.log.trunk_tilt_rad[: tick(2.3) + 1] = math.radians(20.0)  # bent over until 2.3 s
    outcome.log.trunk_tilt_rad[tick(1.6)] = 0.0  # upright for one tick on the way: not for good
    result = metrics.recovery(outcome)
    assert result.recovered
    assert result.settle_time_s == pytest.approx(2.301 - PUSH.end_s, abs=1e-9)


def test_settle_time_from_the_last_of_several_disturbances() -> None:
    box = BoxThrow(speed_mps=5.0, start_s=1.2, launch_distance_m=0.6)  # reaches its target 1.32 s
    scenario = Scenario(controller="stepping", sim_time_s=RUN_S, pushes=(PUSH,), boxes=(box,))
    outcome = standing_outcome(scenario)
    assert metrics.last_disturbance_end_s(outcome) == pytest.approx(1.32)
    outcome.log.pelvis_tilt_rad[: tick(2.0) + 1] = math.radians(8.0)
    assert metrics.recovery(outcome).settle_time_s == pytest.approx(2.001 - 1.32, abs=1e-9)


def test_without_disturbances_the_settle_time_counts_from_the_start() -> None:
    outcome = standing_outcome(Scenario(controller="postural", sim_time_s=RUN_S))
    assert metrics.last_disturbance_end_s(outcome) == 0.0
    outcome.log.upper_body_pose_error_rad[: tick(0.3) + 1] = math.radians(12.0)
    assert metrics.recovery(outcome).settle_time_s == pytest.approx(0.301, abs=1e-9)


def test_bent_over_at_rest_has_survived_but_not_recovered() -> None:
    outcome = standing_outcome()
    outcome.log.trunk_tilt_rad[:] = math.radians(45.0)
    outcome.log.pelvis_tilt_rad[:] = math.radians(20.0)
    result = metrics.summary(outcome)
    assert result["survived"] is True
    assert result["recovered"] is False
    assert result["final_trunk_tilt_deg"] == pytest.approx(45.0)
    assert result["final_pelvis_tilt_deg"] == pytest.approx(20.0)


def test_the_summary_reports_every_new_field_as_json() -> None:
    result = metrics.summary(standing_outcome())
    for key in (
        "recovered",
        "survived",
        "settle_time_s",
        "final_trunk_tilt_deg",
        "final_pelvis_tilt_deg",
        "upper_body_pose_error_deg",
        "com_height_error",
        "recovery_checks",
        "foot_events",
        "step_events",
    ):
        assert key in result
    json.dumps(result, allow_nan=False)


def test_tilt_of_quaternions() -> None:
    rotations = Rotation.from_euler(
        "xyz", [[30.0, 0.0, 0.0], [0.0, -12.0, 0.0], [0.0, 0.0, 80.0], [3.0, 4.0, 50.0]], True
    )
    tilts = np.degrees(tilt_from_quaternions_rad(rotations.as_quat()))  # scipy: (x, y, z, w)
    expected = np.degrees(np.arccos(rotations.as_matrix()[:, 2, 2]))
    assert tilts == pytest.approx(expected, abs=1e-5)  # arccos near 1: 1e-6° of rounding
    assert tilts[:3] == pytest.approx([30.0, 12.0, 0.0], abs=1e-5)
    assert tilt_from_quaternions_rad(2.0 * rotations.as_quat()) == pytest.approx(
        np.radians(tilts), abs=1e-12
    )


# ------------------------------------------------------------------------------ foot events
def test_a_foot_postural_balance_lifts_and_puts_down_elsewhere_is_a_step() -> None:
    outcome = standing_outcome()
    lift(outcome, "right", 1.2, 1.45)
    set_foot(outcome, "right", slice(tick(1.45), None), np.array([0.05, -0.1, 0.0]))
    events = metrics.foot_events(outcome)
    assert [(e.kind, e.time_s, e.foot, e.phase) for e in events] == [
        ("liftoff", 1.2, "right", "postural"),
        ("touchdown", 1.45, "right", "postural"),
    ]
    assert events[0].position_m == [0.0, -0.1, 0.0]
    assert events[1].position_m == [0.05, -0.1, 0.0]
    result = metrics.summary(outcome)
    assert result["steps"] == 1
    assert result["step_lengths"] == pytest.approx([0.05])
    (step,) = result["step_events"]
    assert step["swing_foot"] == "right"
    assert step["phase_at_liftoff"] == "postural"
    assert (step["liftoff_time_s"], step["touchdown_time_s"]) == (1.2, 1.45)
    assert len(result["foot_events"]) == 2


def test_a_foot_put_back_within_two_centimetres_is_an_event_but_not_a_step() -> None:
    outcome = standing_outcome()
    lift(outcome, "left", 1.1, 1.2)
    set_foot(outcome, "left", slice(tick(1.2), None), np.array([0.015, 0.1, 0.0]))
    result = metrics.summary(outcome)
    assert [e["kind"] for e in result["foot_events"]] == ["liftoff", "touchdown"]
    assert result["steps"] == 0
    assert result["step_events"] == []


def test_every_flight_counts_including_those_of_the_stepping_phases() -> None:
    outcome = standing_outcome(Scenario(controller="stepping", sim_time_s=RUN_S, pushes=(PUSH,)))
    set_records(outcome, slice(tick(0.8), tick(1.1)), phase=Phase.LIFTING, swing_foot="left")
    lift(outcome, "left", 0.8, 1.1)  # the controller's step: 0.3 m
    set_foot(outcome, "left", slice(tick(1.1), None), np.array([0.3, 0.1, 0.0]))
    lift(outcome, "right", 1.3, 1.5)  # postural balance lifts the other foot: 0.25 m
    set_foot(outcome, "right", slice(tick(1.5), None), np.array([0.25, -0.1, 0.0]))
    result = metrics.summary(outcome)
    assert result["steps"] == 2
    assert [s["phase_at_liftoff"] for s in result["step_events"]] == ["lifting", "postural"]
    assert result["step_lengths"] == pytest.approx([0.3, 0.25])


def test_contact_bounces_are_not_events() -> None:
    outcome = standing_outcome()
    lift(outcome, "right", 1.0, 1.3)
    set_foot(outcome, "right", slice(tick(1.3), None), np.array([0.2, -0.1, 0.0]))
    lift(outcome, "right", 1.303, 1.306)  # 3 ms bounce after the touchdown
    contact = outcome.log.feet_in_contact
    for i in range(tick(1.15), tick(1.152)):  # a 2 ms scuff in mid-air
        contact[i] = np.array([True, True])
    events = metrics.foot_events(outcome)
    assert [(e.kind, e.time_s) for e in events] == [("liftoff", 1.0), ("touchdown", 1.3)]
    assert metrics.summary(outcome)["steps"] == 1


def test_a_foot_still_in_the_air_at_the_end_has_a_liftoff_only() -> None:
    outcome = standing_outcome()
    lift(outcome, "left", 2.5, RUN_S + DT_S)
    events = metrics.foot_events(outcome)
    assert [(e.kind, e.foot) for e in events] == [("liftoff", "left")]
    assert metrics.summary(outcome)["steps"] == 0


def test_phase_timeline_has_no_zero_length_entries() -> None:
    outcome = standing_outcome(Scenario(controller="stepping", sim_time_s=RUN_S, pushes=(PUSH,)))
    set_records(outcome, slice(tick(0.8), tick(0.9)), phase=Phase.LIFTING, swing_foot="left")
    set_records(outcome, slice(tick(0.9), tick(1.0)), phase=Phase.LANDING, swing_foot="left")
    # the touchdown tick: still landing, the swing foot already cleared
    set_records(outcome, slice(tick(1.0), tick(1.0) + 1), phase=Phase.LANDING, touchdown=True)
    set_records(outcome, slice(tick(1.5), tick(1.5) + 1), swing_foot="right")  # one tick
    timeline = metrics.phase_timeline(outcome)
    assert [(p["phase"], p["swing_foot"]) for p in timeline] == [
        ("postural", None),
        ("lifting", "left"),
        ("landing", "left"),
        ("postural", None),
        ("postural", "right"),
        ("postural", None),
    ]
    assert all(p["end"] > p["start"] for p in timeline)
    assert all(a["end"] == b["start"] for a, b in itertools.pairwise(timeline))
    assert timeline[2]["end"] == pytest.approx(1.0)  # the touchdown tick ends the landing

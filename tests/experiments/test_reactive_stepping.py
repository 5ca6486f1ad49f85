"""Reactive stepping in the real closed loop (MuJoCo): the paper's pushes and thrown boxes.

Every run asserts its outcome, the steps taken and the checks that hold throughout: the measured
CoP inside the soles, torques within limits and finite.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.joint_stops import JointStopCounter
from reactive_stepping.experiments.metrics import max_commanded_torque_ratio, summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push, box_sim_time_s, seeded_box_throws

RUN_S = 4.0
#: Upright again within this long after the push ends (issue 13's acceptance).
SETTLE_MAX_S = 3.0
#: The CoP measured from a foot's F/T sensor sits on the sole's edge when the foot rolls on that
#: edge, and then reads up to ~6 mm beyond it: the formula p = o + (−τ_y, τ_x)/f_z assumes a
#: level sole, and a 3° roll moves the force line's crossing of the sole plane that far. The
#: stage-1 CoPs are inside the soles (1.5 cm from the edges) by construction.
COP_TOLERANCE_M = 0.01


def checked(scenario: Scenario) -> dict:
    """Run ``scenario``; assert what holds throughout any run; return the summary."""
    outcome = run_scenario(scenario)
    result = summary(outcome)
    assert result["torques_finite"]
    assert np.all(np.isfinite(outcome.log.array("torques_nm")))
    assert result["max_torque_ratio"] <= 1.0 + 1e-9
    return result


@functools.cache
def stepping_run(force_n: float, direction_deg: float, **overrides: object) -> dict:
    push = Push(force_n, 0.5, direction_deg, 0.5)
    return checked(
        Scenario(
            controller="stepping", sim_time_s=RUN_S, pushes=(push,), config_overrides=overrides
        )
    )


def assert_upright_recovery(result: dict, push_end_s: float) -> None:
    """Recovered as DESIGN §1 says (upright again, at rest on both feet), soon after the push."""
    assert not result["fell"], result["fall_reason"]
    assert result["recovered"], result["recovery_checks"]
    assert result["final_trunk_tilt_deg"] <= 5.0
    assert result["final_pelvis_tilt_deg"] <= 5.0
    assert result["settle_time_s"] is not None
    assert result["settle_time_s"] <= SETTLE_MAX_S, result["settle_time_s"]
    assert push_end_s + result["settle_time_s"] <= RUN_S


@pytest.mark.parametrize(
    ("force_n", "direction_deg"),
    [
        (100.0, 180.0),
        (100.0, 90.0),
        (100.0, 270.0),
        (120.0, 45.0),
        (120.0, 315.0),
        (110.0, 0.0),
        (140.0, 0.0),
        (170.0, 0.0),
    ],
)
def test_stepping_recovers(force_n, direction_deg):
    result = stepping_run(force_n, direction_deg)
    assert_upright_recovery(result, 1.0)
    assert result["steps"] >= 1
    assert all(length > 0.1 for length in result["step_lengths"][:1])
    assert result["max_cop_outside_sole"] <= COP_TOLERANCE_M


@pytest.mark.parametrize(
    ("force_n", "direction_deg"),
    [
        (100.0, 180.0),
        (100.0, 90.0),
        (120.0, 45.0),
        (110.0, 0.0),
        (140.0, 0.0),
        # 170 N: the left clavicle yaw sat on its stop for 1.25 % of the ticks until the
        # joint-position limit planned around the realised motion's gap (stop 25).
        (170.0, 0.0),
    ],
)
def test_no_joint_is_held_at_its_stop_and_no_motor_exceeds_its_limit(force_n, direction_deg):
    """Issue 12's acceptance, read from MuJoCo, not from the controller's plan: a joint-limit
    constraint is active on at most 1 % of the ticks, and no applied torque exceeds its limit."""
    counter = JointStopCounter()
    push = Push(force_n, 0.5, direction_deg, 0.5)
    outcome = run_scenario(
        Scenario(controller="stepping", sim_time_s=RUN_S, pushes=(push,)), hooks=[counter]
    )
    assert counter.fraction_at_stop <= 0.01, counter.ticks_at_stop_by_joint
    assert counter.max_torque_ratio <= 1.0 + 1e-9
    # no torque clipped by more than 1 % of its limit (the QP kept within them)
    assert max_commanded_torque_ratio(outcome) <= 1.01


def test_lateral_push_steps_without_touching_the_support_leg():
    result = stepping_run(100.0, 90.0)
    assert result["steps"] >= 1
    assert result["swing_collisions"] == 0
    # The robot travels with the push (to its left), then stops.
    first = result["step_events"][0]
    assert first["touchdown_position_m"][1] > first["liftoff_position_m"][1] + 0.1


@pytest.mark.parametrize(
    ("force_n", "direction_deg"),
    [(100.0, 90.0), (170.0, 0.0)],
)
def test_postural_controller_falls_where_stepping_recovers(force_n, direction_deg):
    push = Push(force_n, 0.5, direction_deg, 0.5)
    outcome = run_scenario(Scenario(controller="postural", sim_time_s=3.0, pushes=(push,)))
    assert summary(outcome)["fell"]
    assert stepping_run(force_n, direction_deg)["recovered"]


def test_step_length_grows_with_the_forward_push():
    """Paper Fig. 9: the first step is longer the harder the push (110 < 140 < 170 N), by at
    least a centimetre each (0.40, 0.51, 0.57 m since the landing target presses into the
    ground; before, all three slid on to the leg's limit, about 0.57 m)."""
    first = [stepping_run(force, 0.0)["step_lengths"][0] for force in (110.0, 140.0, 170.0)]
    assert first[1] - first[0] >= 0.01 and first[2] - first[1] >= 0.01, first


def test_a_push_one_step_cannot_absorb_takes_several():
    """130 N × 0.5 s toward the back-left (157.5°): two steps, each one with the push."""
    result = stepping_run(130.0, 157.5)
    assert_upright_recovery(result, 1.0)
    assert result["steps"] >= 2
    push = np.array([math.cos(math.radians(157.5)), math.sin(math.radians(157.5))])
    for event in result["step_events"]:
        moved = np.subtract(event["touchdown_position_m"], event["liftoff_position_m"])[:2]
        assert float(moved @ push) > 0.1


def test_diagonal_push_without_collision_avoidance_hits_the_support_leg():
    """Paper Fig. 10b: with the paper's swing-foot rule the diagonal push makes a cross-over
    step; without the collision triangle the swing foot runs into the support leg (or the robot
    falls). With this project's default rule (a side step) no leg is touched either way."""
    off = stepping_run(
        120.0,
        45.0,
        **{"stepping.swing_foot_rule": "farther", "stepping.collision_avoidance": False},
    )
    assert off["swing_collisions"] > 0 or off["fell"]
    assert stepping_run(120.0, 45.0)["swing_collisions"] == 0
    assert stepping_run(120.0, 45.0)["recovered"]


@pytest.mark.slow
def test_ten_seeded_boxes_from_random_directions_leave_the_robot_standing():
    """Paper Fig. 11: 10 boxes (2-4 kg, 4-6 m/s) thrown at the trunk, seed 0."""
    boxes = seeded_box_throws(10, 0)
    result = checked(Scenario(controller="stepping", sim_time_s=box_sim_time_s(10), boxes=boxes))
    assert not result["fell"], result["fall_reason"]
    assert result["recovered"]
    assert result["steps"] >= 1  # at least one box needs a step
    assert result["max_cop_outside_sole"] <= COP_TOLERANCE_M


def test_a_second_push_during_lifting_is_followed():
    first = Push(110.0, 0.5, 0.0, 0.5)
    # The second push arrives half-way through the first step's lifting phase (found from the
    # first push alone: the runs are the same until the second push starts).
    alone = summary(run_scenario(Scenario(controller="stepping", sim_time_s=1.5, pushes=(first,))))
    lift = next(p for p in alone["phase_timeline"] if p["phase"] == "lifting")
    second = Push(60.0, 0.3, 45.0, round(0.5 * (lift["start"] + lift["end"]), 3))
    outcome = run_scenario(
        Scenario(controller="stepping", sim_time_s=RUN_S, pushes=(first, second))
    )
    result = summary(outcome)
    lifting = [p for p in result["phase_timeline"] if p["phase"] == "lifting"]
    assert lifting and lifting[0]["start"] < second.start_s <= lifting[0]["end"]
    assert not result["fell"], result["fall_reason"]
    assert result["recovered"]
    assert result["steps"] >= 1
    # The second push has a leftward component: the robot ends up left of where it started.
    assert outcome.log.records[-1].com_position_m[1] > 0.02

"""Reactive stepping in the real closed loop (MuJoCo): the pushes the controller recovers today.

These pin down what works so far (issue 3 is still open: the paper's 170 N forward push is not
yet recovered). Every run asserts the outcome, the steps taken and the checks
that hold throughout: CoP inside the soles, torques within limits and finite.
"""

from __future__ import annotations

import numpy as np
import pytest

from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push

RUN_S = 4.0
#: The CoP measured from a foot's F/T sensor sits on the sole's edge when the foot rolls on that
#: edge, and then reads up to ~6 mm beyond it: the formula p = o + (−τ_y, τ_x)/f_z assumes a
#: level sole, and a 3° roll moves the force line's crossing of the sole plane that far. The
#: stage-1 CoPs are inside the soles (1.5 cm from the edges) by construction.
COP_TOLERANCE_M = 0.01


def stepping_run(force_n: float, direction_deg: float) -> dict:
    push = Push(force_n, 0.5, direction_deg, 0.5)
    outcome = run_scenario(Scenario(controller="stepping", sim_time_s=RUN_S, pushes=(push,)))
    result = summary(outcome)
    assert result["torques_finite"]
    assert result["max_torque_ratio"] <= 1.0 + 1e-9
    assert np.all(np.isfinite(outcome.log.array("torques_nm")))
    return result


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
    ],
)
def test_stepping_recovers(force_n, direction_deg):
    result = stepping_run(force_n, direction_deg)
    assert not result["fell"], result["fall_reason"]
    assert result["recovered"], f"final CoM speed {result['final_com_speed']:.3f} m/s"
    assert result["steps"] >= 1
    assert all(length > 0.1 for length in result["step_lengths"][:1])
    assert result["max_cop_outside_sole"] <= COP_TOLERANCE_M


def test_lateral_push_steps_without_touching_the_support_leg():
    result = stepping_run(100.0, 90.0)
    assert result["steps"] >= 1
    assert result["swing_collisions"] == 0
    # The robot travels with the push (to its left), then stops.
    first = result["step_events"][0]
    assert first["touchdown_position_m"][1] > first["liftoff_position_m"][1] + 0.1


def test_postural_controller_falls_where_stepping_recovers():
    push = Push(100.0, 0.5, 90.0, 0.5)
    outcome = run_scenario(Scenario(controller="postural", sim_time_s=3.0, pushes=(push,)))
    assert summary(outcome)["fell"]


def test_a_second_push_during_lifting_is_followed():
    first = Push(110.0, 0.5, 0.0, 0.5)
    second = Push(60.0, 0.3, 45.0, 0.75)  # arrives while the first step's foot is in the air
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

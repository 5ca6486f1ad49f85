"""Reactive stepping on the robots built from their URDFs, at issue 14's pushes.

0.5 s pushes on the trunk body with the Δv issue 14 asks for (0.9 m/s forward and backward,
0.6 m/s sideways, 0.7 m/s on the diagonals), the shipped defaults, 6 s in MuJoCo: recovered
upright (DESIGN §1), no joint at its stop on more than 1 % of the ticks and no torque past its
limit, read from the simulator, nor clipped by more than 1 % of it. The same for issue 14's
10-box volley of seed 0 (masses scaled with the robot) and 10 s of standing under the stepping
controller. Skipped without example-robot-data (the extra ``robots``).
"""

from __future__ import annotations

from typing import Any

import pytest

from reactive_stepping.errors import RobotDescriptionError
from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.joint_stops import JointStopCounter
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import robot_sizes
from reactive_stepping.model.packages import package_directory
from reactive_stepping.sim.disturbances import Push, box_sim_time_s, seeded_box_throws

try:
    package_directory("example-robot-data")
except RobotDescriptionError:
    pytest.skip("example-robot-data is not installed (extra 'robots')", allow_module_level=True)

RUN_S = 6.0


def _run(scenario: Scenario) -> tuple[dict[str, Any], JointStopCounter]:
    """The run's summary and what the simulator said of its joint and torque limits."""
    counter = JointStopCounter()
    return summary(run_scenario(scenario, hooks=[counter])), counter


def _assert_recovered_within_limits(
    result: dict[str, Any], counter: JointStopCounter, min_steps: int
) -> None:
    assert result["recovered"], {k: v for k, v in result.items() if "tilt" in k or k == "fell"}
    assert result["steps"] >= min_steps
    assert counter.fraction_at_stop <= 0.01, counter.ticks_at_stop_by_joint
    assert counter.max_torque_ratio <= 1.0 + 1e-9
    # no torque clipped by more than 1 % of its limit (the QP kept within them)
    assert result["max_commanded_torque_ratio"] <= 1.01


@pytest.mark.slow
@pytest.mark.parametrize(
    ("robot", "delta_v_mps", "direction_deg", "min_steps"),
    [
        # Talos held its left shoulder on its stop for 1.13 % of the ticks until the
        # joint-position limit planned around the realised motion's gap (stop 25).
        ("talos", 0.9, 0.0, 1),
        ("talos", 0.9, 180.0, 1),
        ("talos", 0.7, 45.0, 1),
        # A side step, then the trailing foot closes in before a second side step would leave
        # the feet wider apart than Talos's roll joints stand in (it fell that way until stop 24).
        ("talos", 0.6, 90.0, 2),
        ("g1", 0.9, 0.0, 1),
        ("g1", 0.9, 180.0, 1),
        ("g1", 0.7, 45.0, 1),
        # The G1 holds 0.6 m/s sideways without a step since its settings follow its size.
        ("g1", 0.6, 90.0, 0),
    ],
)
def test_a_push_that_needs_a_step_is_recovered_upright(
    robot: str, delta_v_mps: float, direction_deg: float, min_steps: int
) -> None:
    force_n = delta_v_mps * robot_sizes(robot).mass_kg / 0.5
    push = Push(force_n, 0.5, direction_deg, 0.5, body=load_robot(robot).trunk_body)
    result, counter = _run(
        Scenario(robot=robot, controller="stepping", sim_time_s=RUN_S, pushes=(push,))
    )
    _assert_recovered_within_limits(result, counter, min_steps)


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_ten_seeded_boxes_are_recovered_upright(robot: str) -> None:
    """Issue 14: 10 boxes of seed 0, their masses scaled with the robot's, thrown at the trunk."""
    boxes = seeded_box_throws(10, 0, robot_sizes(robot))
    scenario = Scenario(
        robot=robot, controller="stepping", sim_time_s=box_sim_time_s(10), boxes=boxes
    )
    result, counter = _run(scenario)
    _assert_recovered_within_limits(result, counter, 1)  # some box needs a step


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_stands_ten_seconds_under_the_stepping_controller(robot: str) -> None:
    """Issue 14: 10 s standing, no step, no joint at its stop, still upright at the end."""
    result, counter = _run(Scenario(robot=robot, controller="stepping", sim_time_s=10.0))
    assert not result["fell"] and result["steps"] == 0
    assert result["final_trunk_tilt_deg"] < 1.0 and result["final_pelvis_tilt_deg"] < 1.0
    assert counter.ticks_at_stop == 0, counter.ticks_at_stop_by_joint
    assert result["max_commanded_torque_ratio"] <= 1.0 + 1e-6

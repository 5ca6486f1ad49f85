"""The robots built from their URDFs stand, and recover upright from mild pushes, under postural
balance.

A check of the model layer in the closed loop (limits, standing pose, contacts, sensor frames,
gravity compensation), not of the controller's tuning: 2 s in MuJoCo with the shipped defaults.
Skipped without example-robot-data (the extra ``robots``).
"""

from __future__ import annotations

import numpy as np
import pytest

from reactive_stepping.errors import RobotDescriptionError
from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import robot_sizes
from reactive_stepping.model.packages import package_directory
from reactive_stepping.sim.disturbances import Push

try:
    package_directory("example-robot-data")
except RobotDescriptionError:
    pytest.skip("example-robot-data is not installed (extra 'robots')", allow_module_level=True)


@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_stands_two_seconds(robot: str) -> None:
    outcome = run_scenario(Scenario(robot=robot, controller="postural", sim_time_s=2.0))
    log = outcome.log
    assert not outcome.fell, outcome.fall_reason
    assert np.array(log.feet_in_contact).all()
    assert log.leg_collisions == []
    pelvis = np.array(log.pelvis_height_m)
    assert np.ptp(pelvis) < 0.01 * pelvis[0]
    assert np.degrees(log.trunk_tilt_rad.max()) < 1.0
    assert np.degrees(log.pelvis_tilt_rad.max()) < 1.0
    # The feet carry the weight evenly, and no motor is near its limit.
    forces = np.array(log.foot_normal_force_n)[-100:]
    weight = outcome.total_mass_kg * 9.81
    np.testing.assert_allclose(forces.sum(axis=1), weight, rtol=0.02)
    np.testing.assert_allclose(forces[:, 0], forces[:, 1], rtol=0.05)
    assert np.max(np.abs(np.array(log.torques_nm)) / outcome.torque_limits_nm) < 0.5


@pytest.mark.parametrize("robot", ["g1", "talos"])
@pytest.mark.parametrize("direction_deg", [0.0, 90.0])
def test_a_mild_push_is_recovered_upright(robot: str, direction_deg: float) -> None:
    """A 0.5 s push on the trunk that changes the CoM speed by 0.375 m/s (the G1: 25 N), under
    postural balance: upright and at rest again (DESIGN §1) at 6 s. Forward on the G1 this
    once ended with the knees hyperextended on their stops and the pelvis tilted 23°
    (knee_ranges in control/momentum/context.py)."""
    description = load_robot(robot)
    force_n = 0.375 * robot_sizes(robot).mass_kg / 0.5
    push = Push(force_n, 0.5, direction_deg, 0.5, body=description.trunk_body)
    outcome = run_scenario(
        Scenario(robot=robot, controller="postural", sim_time_s=6.0, pushes=(push,))
    )
    result = summary(outcome)
    assert result["recovered"], {k: v for k, v in result.items() if "tilt" in k or "error" in k}
    assert result["max_cop_outside_sole"] < 1e-3

"""The capture-point stepping baseline in the real closed loop (MuJoCo).

It recovers a push that postural balance cannot: 100 N × 0.5 s backward (Δv = 0.89 m/s on
56 kg, above the LIP no-step bound of ~0.83 m/s for this robot).
"""

from __future__ import annotations

import numpy as np

from reactive_stepping.experiments.closed_loop import build_controller, run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push

BACKWARD = Push(100.0, 0.5, 180.0, 0.5)


def test_build_controller_makes_the_baseline_with_its_overrides():
    from reactive_stepping.control.behaviors.capture_point import CapturePointController

    scenario = Scenario(
        controller="capture-point",
        config_overrides={"capture_point.swing_duration_time_constants": 1.2},
    )
    controller = build_controller(scenario)
    assert isinstance(controller, CapturePointController)
    assert controller.cp_config.swing_duration_time_constants == 1.2


def test_capture_point_stepping_recovers_a_push_postural_balance_cannot():
    postural = summary(
        run_scenario(Scenario(controller="postural", sim_time_s=3.0, pushes=(BACKWARD,)))
    )
    assert postural["fell"]
    # 6 s: the baseline's second step lands late and, with the pelvis task at the pendulum's
    # frequency (stop 13), its trunk is upright again 3.0 s after the push (at 4 s: 5.3°).
    outcome = run_scenario(Scenario(controller="capture-point", sim_time_s=6.0, pushes=(BACKWARD,)))
    result = summary(outcome)
    assert not result["fell"], result["fall_reason"]
    assert result["recovered"], result["recovery_checks"]
    assert result["steps"] >= 1
    assert result["torques_finite"] and result["max_torque_ratio"] <= 1.0 + 1e-9
    # It stepped backward: the robot ends behind where it stood.
    assert outcome.log.records[-1].com_position_m[0] < -0.1
    assert np.all(np.isfinite(outcome.log.array("torques_nm")))

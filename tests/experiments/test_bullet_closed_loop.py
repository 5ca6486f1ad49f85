"""Issue 16 acceptance, in the real closed loop in PyBullet (the paper's engine), with the
controller's defaults unchanged: the robot stands 10 s; postural balance recovers 50 N × 0.5 s
pushes from eight directions; reactive stepping recovers the paper's pushes (170 N forward,
120 N at 45°) and 100 N backward and to either side, upright again (DESIGN §1).
"""

from __future__ import annotations

import pytest

from reactive_stepping.experiments.closed_loop import run_scenario
from reactive_stepping.experiments.metrics import summary
from reactive_stepping.experiments.scenario import Scenario
from reactive_stepping.sim.disturbances import Push

RUN_S = 4.0
SETTLE_MAX_S = 3.0


def bullet_run(controller: str, pushes: tuple[Push, ...], sim_time_s: float = RUN_S) -> dict:
    result = summary(
        run_scenario(
            Scenario(controller=controller, sim_time_s=sim_time_s, pushes=pushes, engine="bullet")
        )
    )
    assert result["torques_finite"]
    assert result["max_torque_ratio"] <= 1.0 + 1e-9
    return result


def assert_upright(result: dict, push_end_s: float, settle_max_s: float) -> None:
    assert not result["fell"], result["fall_reason"]
    assert result["recovered"], result["recovery_checks"]
    assert result["final_trunk_tilt_deg"] <= 5.0 and result["final_pelvis_tilt_deg"] <= 5.0
    assert result["settle_time_s"] is not None and result["settle_time_s"] <= settle_max_s
    assert push_end_s + result["settle_time_s"] <= result["sim_time"]


def test_stands_10_s_in_bullet():
    result = bullet_run("postural", (), sim_time_s=10.0)
    assert result["recovered"] and result["steps"] == 0
    assert result["final_trunk_tilt_deg"] <= 1.0


@pytest.mark.parametrize("direction_deg", [0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0])
def test_postural_balance_recovers_50_n_in_bullet(direction_deg):
    result = bullet_run("postural", (Push(50.0, 0.5, direction_deg, 0.5),))
    assert_upright(result, 1.0, 2.5)
    assert result["steps"] == 0


@pytest.mark.parametrize(
    ("force_n", "direction_deg"),
    [(170.0, 0.0), (120.0, 45.0), (100.0, 180.0), (100.0, 90.0), (100.0, 270.0)],
)
def test_stepping_recovers_the_paper_pushes_in_bullet(force_n, direction_deg):
    result = bullet_run("stepping", (Push(force_n, 0.5, direction_deg, 0.5),))
    assert_upright(result, 1.0, SETTLE_MAX_S)
    assert result["steps"] >= 1

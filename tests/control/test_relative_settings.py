"""Settings relative to the robot (control/config.py): the units follow each robot's sizes, and
the paper robot's values are its former SI ones."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from reactive_stepping.control.config import ControllerConfig
from reactive_stepping.control.controller import BalanceController
from reactive_stepping.control.momentum.context import RobotConstants
from reactive_stepping.model.description import load_robot
from reactive_stepping.model.dynamics import RobotModel
from reactive_stepping.model.sizes import RobotSizes

#: Suffix -> the robot size it multiplies.
UNITS = {
    "_leg_lengths": lambda s: s.leg_length_m,
    "_stance_widths": lambda s: s.stance_width_m,
    "_sole_lengths": lambda s: s.sole_length_m,
    "_sole_widths": lambda s: s.sole_width_m,
    "_weights": lambda s: s.weight_n,
    "_omega2": lambda s: s.natural_frequency_radps**2,
    "_omega": lambda s: s.natural_frequency_radps,
    "_g": lambda s: s.gravity_mps2,
    "_time_constants": lambda s: s.time_constant_s,
}

#: The paper robot's former SI defaults (stop 17), by today's key.
PAPER_SI = {
    "momentum.cop_margin_sole_widths": 0.015,
    "momentum.min_normal_force_weights": 20.0,
    "momentum.swing_kp_omega2": 2500.0,
    "momentum.swing_kd_omega": 100.0,
    "momentum.swing_max_acceleration_g": 100.0,
    "momentum.swing_max_angular_acceleration_omega2": 1000.0,
    "momentum.pelvis_kp_omega2": 12.3,
    "momentum.pelvis_kd_omega": 7.0,
    "momentum.upper_body_kp_omega2": 100.0,
    "momentum.upper_body_kd_omega": 20.0,
    "momentum.posture_kp_omega2": 25.0,
    "momentum.posture_kd_omega": 10.0,
    "postural.com_stiffness_omega2": 40.0,
    "postural.com_damping_omega": 12.6,
    "postural.angular_damping_omega": 10.0,
    "postural.settle_reach_leg_lengths": 0.45,
    "stepping.alpha_stance_widths": 0.04,
    "stepping.landing_switch_distance_sole_lengths": 0.02,
    "stepping.collision_half_base_leg_lengths": 0.6,
    "stepping.collision_height_leg_lengths": 0.6,
    "stepping.landing_clearance_sole_widths": 0.04,
    "stepping.max_step_length_leg_lengths": 0.6,
    "stepping.crossover_margin_sole_widths": 0.055,
    "stepping.com_stiffness_omega2": 10.0,
    "stepping.angular_damping_omega": 10.0,
    "stepping.vertical_damping_omega": 12.6,
    "stepping.max_swing_height_leg_lengths": 0.08,
    "stepping.liftoff_clearance_leg_lengths": 0.01,
    "stepping.touchdown_height_leg_lengths": 0.01,
    "stepping.landing_press_leg_lengths": 0.02,
    "contact.touchdown_force_weights": 30.0,
    "contact.liftoff_force_weights": 10.0,
    "contact.ground_height_leg_lengths": 0.005,
    "indicators.trigger.linear_omega": 4.0,
    "indicators.lift.linear_omega": 2.0,
    "indicators.target.angular_omega": 25.0,
}


@pytest.fixture(scope="module")
def paper() -> RobotModel:
    return RobotModel(load_robot("paper_humanoid"))


def _value(config: ControllerConfig, key: str) -> float:
    node: object = config
    for part in key.split("."):
        node = getattr(node, part)
    return float(node[0]) if isinstance(node, tuple) else float(node)  # type: ignore[arg-type]


def _unit(key: str):
    return next(f for suffix, f in UNITS.items() if key.endswith(suffix))


@pytest.mark.parametrize("key", sorted(PAPER_SI))
def test_the_paper_robots_values_are_its_former_si_values(paper, key):
    """Each default × its unit on the paper robot is the former SI value, to 0.5 %."""
    value = _value(ControllerConfig(), key) * _unit(key)(paper.sizes)
    assert value == pytest.approx(PAPER_SI[key], rel=5e-3)


def test_every_unit_suffix_is_known():
    """Every number of the configuration either has a unit suffix of the table or is one of
    the robot-independent kinds (seconds, angles, weights, ratios, counts)."""
    independent = ("_s", "_rad", "_deg", "_factor", "_fraction", "_scale", "_slope")
    for group in dataclasses.fields(ControllerConfig):
        node = getattr(ControllerConfig(), group.name)
        for f in dataclasses.fields(node):
            name = f.name
            if any(name.endswith(s) for s in UNITS) or name.endswith(independent):
                continue
            value = getattr(node, name)
            assert (
                not isinstance(value, float)
                or "weight" in name
                or name
                in {
                    "respected_weight",
                    "force_regularization",
                    "acceleration_regularization",
                    "friction_margin",
                    "step_time_constants",
                    "max_lowering_leg_lengths",
                }
            ), f"{group.name}.{name} has no unit suffix"


@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_forces_lengths_and_gains_follow_the_robot(robot, paper):
    """The controller's resolved thresholds scale with each robot's weight, sizes and ω."""
    model = RobotModel(load_robot(robot))
    sizes = model.sizes
    config = ControllerConfig()
    controller = BalanceController(model, config)
    liftoff, touchdown = controller.contacts.thresholds_n
    assert touchdown == pytest.approx(config.contact.touchdown_force_weights * sizes.weight_n)
    assert liftoff == pytest.approx(config.contact.liftoff_force_weights * sizes.weight_n)
    assert controller.momentum.min_normal_force_n == pytest.approx(
        config.momentum.min_normal_force_weights * sizes.weight_n
    )
    constants = RobotConstants.of(model)
    assert constants.natural_frequency_radps == pytest.approx(np.sqrt(9.81 / sizes.com_height_m))
    kp, kd = controller.upper_body.gains
    omega = sizes.natural_frequency_radps
    assert kp == pytest.approx(config.momentum.upper_body_kp_omega2 * omega**2)
    assert kd == pytest.approx(config.momentum.upper_body_kd_omega * omega)
    # Not the paper robot's absolute values: another robot, other numbers.
    assert touchdown != pytest.approx(30.0, rel=0.05)


def test_sizes_are_what_the_units_are_read_from():
    sizes = RobotSizes(50.0, 0.9, 0.8, 0.2, 0.2, 0.1)
    assert sizes.natural_frequency_radps == pytest.approx(np.sqrt(9.81 / 0.9))
    assert sizes.weight_n == pytest.approx(490.5)
    assert sizes.time_constant_s == pytest.approx(1.0 / sizes.natural_frequency_radps)

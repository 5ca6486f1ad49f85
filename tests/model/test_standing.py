"""The widest stance (model/standing.py): the legs' joint ranges bound it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from reactive_stepping.model import RobotModel
from reactive_stepping.model.dynamics import robot_sizes
from reactive_stepping.model.standing import widest_stance_m

BASE_NQ = 7


def _widest(robot: RobotModel, model: pin.Model) -> float:
    feet = robot.description.feet
    return widest_stance_m(
        model,
        robot.standing_configuration(),
        [f.sole_site for f in feet],
        [[BASE_NQ + robot.joint_names.index(j) for j in f.leg_joints] for f in feet],
        [f.sole_half_width_m for f in feet],
    )


@pytest.mark.parametrize("name", ["paper_humanoid", "g1", "talos"])
def test_the_widest_stance_lies_between_standing_and_the_legs_reach(name: str) -> None:
    sizes = robot_sizes(name)
    assert (
        sizes.stance_width_m + 0.04
        < sizes.widest_stance_m
        < sizes.stance_width_m + 2.0 * (sizes.leg_length_m)
    )


def test_the_joint_ranges_bind_the_widest_stance(robot: RobotModel) -> None:
    """With the leg joints free of their ranges the legs stand wider: the ranges, not the
    solver, set the width; and the size RobotModel reports is this function's result."""
    widest = _widest(robot, robot.pinocchio_model)
    assert robot.sizes.widest_stance_m == widest
    free = pin.Model(robot.pinocchio_model)
    free.lowerPositionLimit = np.full(free.nq, -10.0)
    free.upperPositionLimit = np.full(free.nq, 10.0)
    assert _widest(robot, free) > widest + 0.02


def test_a_leg_whose_roll_range_is_halved_stands_narrower(robot: RobotModel) -> None:
    model = pin.Model(robot.pinocchio_model)
    for foot in robot.description.feet:
        for joint in foot.leg_joints:
            if "roll" in joint:
                i = BASE_NQ + robot.joint_names.index(joint)
                model.lowerPositionLimit[i] *= 0.5
                model.upperPositionLimit[i] *= 0.5
    assert _widest(robot, model) < robot.sizes.widest_stance_m - 0.01

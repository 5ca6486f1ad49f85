"""Shared fixtures of the model tests: the paper humanoid in Pinocchio and in MuJoCo."""

from __future__ import annotations

import mujoco
import pytest

from reactive_stepping.model import RobotDescription, RobotModel, load_robot

ROBOT = "paper_humanoid"


@pytest.fixture(scope="session")
def description() -> RobotDescription:
    return load_robot(ROBOT)


@pytest.fixture(scope="session")
def robot(description: RobotDescription) -> RobotModel:
    return RobotModel(description)


@pytest.fixture(scope="session")
def mj_model(description: RobotDescription) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(description.mjcf_path))


@pytest.fixture()
def mj_data(mj_model: mujoco.MjModel) -> mujoco.MjData:
    return mujoco.MjData(mj_model)

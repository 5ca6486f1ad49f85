"""Robot models: descriptions (data) and the rigid-body dynamics the controller needs."""

from .description import (
    FootDescription,
    RobotDescription,
    available_robots,
    check_robot,
    load_robot,
)
from .dynamics import DynamicsSnapshot, FootKinematics, RobotModel
from .sizes import RobotSizes

__all__ = [
    "DynamicsSnapshot",
    "FootDescription",
    "FootKinematics",
    "RobotDescription",
    "RobotModel",
    "RobotSizes",
    "available_robots",
    "check_robot",
    "load_robot",
]

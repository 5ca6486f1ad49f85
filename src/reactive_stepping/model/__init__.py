"""Robot models: descriptions (data) and the rigid-body dynamics the controller needs."""

from .description import FootDescription, RobotDescription, available_robots, load_robot
from .dynamics import DynamicsSnapshot, FootKinematics, RobotModel

__all__ = [
    "DynamicsSnapshot",
    "FootDescription",
    "FootKinematics",
    "RobotDescription",
    "RobotModel",
    "available_robots",
    "load_robot",
]

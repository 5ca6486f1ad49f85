"""Robot models: descriptions (data) and the rigid-body dynamics the controller needs."""

from .description import FootDescription, RobotDescription, available_robots, load_robot

__all__ = ["FootDescription", "RobotDescription", "available_robots", "load_robot"]

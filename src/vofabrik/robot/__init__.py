"""Robot model: the chain, its forward kinematics and URDF loading."""

from vofabrik.robot.capsules import Capsules
from vofabrik.robot.model import Robot

__all__ = ["Capsules", "Robot"]

"""Robot model: the chain, its forward kinematics and URDF loading."""

from vofabrik.robot.capsules import Capsules, LinkCapsules
from vofabrik.robot.model import Robot

__all__ = ["Capsules", "LinkCapsules", "Robot"]

"""Robot model: the chain, its forward kinematics and URDF loading."""

from vofabrik.robot.model import Capsules, Robot

__all__ = ["Capsules", "Robot"]

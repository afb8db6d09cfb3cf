"""vofabrik: collision-free IK and motion planning for hyper-redundant arms (VO-FABRIK)."""

from vofabrik import robots
from vofabrik.errors import (
    InvalidInputError,
    JointLimitError,
    UnknownNameError,
    UnsupportedJointError,
    UrdfError,
    VofabrikError,
)
from vofabrik.robot import Capsules, Robot
from vofabrik.solver import IKResult, IKStatus, solve_ik

__version__ = "0.1.0"

__all__ = [
    "Capsules",
    "IKResult",
    "IKStatus",
    "InvalidInputError",
    "JointLimitError",
    "Robot",
    "UnknownNameError",
    "UnsupportedJointError",
    "UrdfError",
    "VofabrikError",
    "__version__",
    "robots",
    "solve_ik",
]

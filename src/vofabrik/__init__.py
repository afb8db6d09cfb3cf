"""vofabrik: collision-free IK and motion planning for hyper-redundant arms (VO-FABRIK)."""

# first: clears numba's caches if a source changed (vofabrik._jit.numba_cache), before any
# kernel runs
from vofabrik._jit import numba_cache  # noqa: F401  (imported for that effect)
from vofabrik.errors import (
    InvalidInputError,
    JointLimitError,
    UnknownNameError,
    UnsupportedJointError,
    UrdfError,
    VofabrikError,
)
from vofabrik.goal import Goal
from vofabrik.ik.batch import BatchResult, solve_ik_batch
from vofabrik.ik.result import IKResult, IKStatus
from vofabrik.ik.solver import solve_ik
from vofabrik.planning.bridge import BridgeSettings
from vofabrik.planning.fallback import RRT
from vofabrik.planning.planner import plan
from vofabrik.robot import Capsules, LinkCapsules, Robot, robots
from vofabrik.safety.fcl import CheckReport, check
from vofabrik.scene import Box, Capsule, Mesh, PointCloud, Scene, SceneFileError, Sphere, load_scene
from vofabrik.scene.cloud_io import PointFileError, load_points
from vofabrik.scene.sensed import Sensor
from vofabrik.trajectory import GoalMethod, GoalStatus, StepStatus, Trajectory, TrajectoryFileError
from vofabrik.version import __version__

__all__ = [
    "RRT",
    "BatchResult",
    "Box",
    "BridgeSettings",
    "Capsule",
    "Capsules",
    "CheckReport",
    "Goal",
    "GoalMethod",
    "GoalStatus",
    "IKResult",
    "IKStatus",
    "InvalidInputError",
    "JointLimitError",
    "LinkCapsules",
    "Mesh",
    "PointCloud",
    "PointFileError",
    "Robot",
    "Scene",
    "SceneFileError",
    "Sensor",
    "Sphere",
    "StepStatus",
    "Trajectory",
    "TrajectoryFileError",
    "UnknownNameError",
    "UnsupportedJointError",
    "UrdfError",
    "VofabrikError",
    "__version__",
    "check",
    "load_points",
    "load_scene",
    "plan",
    "robots",
    "solve_ik",
    "solve_ik_batch",
]

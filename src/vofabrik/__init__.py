"""vofabrik: collision-free IK and motion planning for hyper-redundant arms (VO-FABRIK)."""

from typing import Any

# first: clears numba's caches if a source changed (vofabrik.numba_cache), before any kernel runs
from vofabrik import (
    numba_cache,  # noqa: F401  (imported for that effect)
    robots,
)
from vofabrik.batch import BatchResult, solve_ik_batch
from vofabrik.errors import (
    InvalidInputError,
    JointLimitError,
    UnknownNameError,
    UnsupportedJointError,
    UrdfError,
    VofabrikError,
)
from vofabrik.goal import Goal
from vofabrik.planner import plan
from vofabrik.robot import Capsules, Robot
from vofabrik.scene import Box, Capsule, Mesh, PointCloud, Scene, SceneFileError, Sphere, load_scene
from vofabrik.scene.cloud_io import PointFileError, load_points
from vofabrik.scene.sensed import Sensor
from vofabrik.solver import IKResult, IKStatus, solve_ik
from vofabrik.trajectory import GoalMethod, GoalStatus, StepStatus, Trajectory, TrajectoryFileError


def check(scene: Scene, trajectory: Trajectory, **kwargs: Any) -> Any:
    """The independent FCL check (:func:`vofabrik.fcl_check.check`; needs ``vofabrik[check]``)."""
    from vofabrik.fcl_check import check as _check

    return _check(scene, trajectory, **kwargs)


__version__ = "0.1.0"

__all__ = [
    "BatchResult",
    "Box",
    "Capsule",
    "Capsules",
    "Goal",
    "GoalMethod",
    "GoalStatus",
    "IKResult",
    "IKStatus",
    "InvalidInputError",
    "JointLimitError",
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

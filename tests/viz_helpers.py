"""Small scenes and handcrafted trajectories for the viz tests (no planning needed)."""

from __future__ import annotations

import numpy as np

import vofabrik
from vofabrik.scene import Box, Capsule, PointCloud, Scene, Sphere
from vofabrik.trajectory import GoalRecord, GoalStatus, StepRecord, StepStatus, Trajectory

SNAKE_JOINTS = 8


def snake() -> vofabrik.Robot:
    return vofabrik.robots.snake(
        SNAKE_JOINTS, link_length=0.15, link_radius=0.03, limit=np.radians(45)
    )


def mixed_scene() -> Scene:
    """An 8-joint snake with one obstacle of each kind (one of them moving) and two goals."""
    return Scene(
        snake(),
        np.zeros(SNAKE_JOINTS),
        [[0.9, 0.4, 0.1], [0.8, -0.3, 0.0]],
        (
            Sphere([0.6, 0.45, 0.0], 0.08),
            Box([1.0, -0.5, 0.0], [0.1, 0.2, 0.3], rpy=[0.0, 0.0, 0.3]),
            Capsule([0.3, -0.4, -0.2], [0.3, -0.4, 0.3], 0.04),
            PointCloud([[1.3, 0.3, 0.2], [1.3, 0.35, 0.2]], radius=0.02),
            Sphere([0.9, 0.0, 0.5], 0.05, [0.0, 0.0, -0.1]),  # moving down
        ),
        name="mixed",
    )


def sweep(scene: Scene, rows: int = 12, dt: float = 0.2) -> Trajectory:
    """A handcrafted trajectory: joints 1 and 3 sweep; per-step records with known values."""
    n = scene.robot.n_joints
    q = np.zeros((rows, n))
    q[:, 0] = np.linspace(0.0, 0.6, rows)
    q[:, 2] = np.linspace(0.0, -0.4, rows)
    q[:, 4] = np.linspace(0.0, 0.3, rows)
    steps = tuple(
        StepRecord(
            time=dt * (i + 1),
            goal=0 if i < rows // 2 else 1,
            status=StepStatus.HELD if i == 3 else StepStatus.MOVED,
            compute_time=0.001 * (i + 1),
            iterations=10 + i,
            residual=1e-4 * i,
            clearance=0.05 + 0.01 * i,
            joint_displacement=float(np.max(np.abs(q[i + 1] - q[i]))),
            substeps=5,
        )
        for i in range(rows - 1)
    )
    goals = (
        GoalRecord(tuple(scene.goals[0]), GoalStatus.REACHED, rows // 2, 0.001),
        GoalRecord(tuple(scene.goals[1]), GoalStatus.BLOCKED, rows - 1 - rows // 2, 0.2),
    )
    return Trajectory(scene.robot.joint_names, q, dt * np.arange(rows), goals, steps)


def arm_pixels(rgb: np.ndarray) -> np.ndarray:
    """Mask ``(h, w)`` of pixels in the arm's orange (lit or shaded), from an RGB image."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (r > 140) & (r - b > 90) & (r - g > 35) & (g > 50)

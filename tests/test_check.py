"""The independent FCL check catches what it must."""

from __future__ import annotations

import numpy as np
import pytest

import vofabrik
from scenes import snake8
from vofabrik import Trajectory
from vofabrik.safety.fcl import ViolationKind
from vofabrik.scene import Box, Scene, Sphere

pytest.importorskip("coal")
pytest.importorskip("pinocchio")


def straight_swing(arm, q1: np.ndarray, steps: int) -> Trajectory:
    qs = np.linspace(np.zeros(arm.n_joints), q1, steps + 1)
    return Trajectory(arm.joint_names, qs, 0.2 * np.arange(steps + 1))


def test_swept_collision_between_clear_points_is_caught():
    """Both end points clear, the box stands between them: only the sub-steps see it."""
    arm = snake8()
    q1 = np.zeros(8)
    q1[0] = 0.6  # the base yaw swings the straight arm through the box
    scene = Scene(arm, np.zeros(8), [arm.tip(q1)], (Box([0.9, 0.3, 0.0], [0.1, 0.05, 0.3]),))
    traj = straight_swing(arm, q1, 1)
    traj = Trajectory(arm.joint_names, traj.positions, traj.times)
    scene_fast = Scene(arm, np.zeros(8), [arm.tip(q1)], scene.obstacles)
    report = vofabrik.check(scene_fast, traj)
    kinds = {v.kind for v in report.violations}
    assert ViolationKind.COLLISION in kinds
    assert any(0 < v.at < 1 for v in report.violations if v.kind is ViolationKind.COLLISION)
    assert ViolationKind.VELOCITY in kinds  # 0.6 rad in 0.2 s > 1 rad/s
    assert not report.ok


def test_limit_and_self_collision_are_caught():
    arm = vofabrik.robots.float_arm()
    q = np.zeros(19)
    q[1::2] = np.radians(45)
    q[2::2] = np.radians(45)
    q[3] = 0.9  # past its limit
    traj = Trajectory(arm.joint_names, np.stack([np.zeros(19), q]), [0.0, 0.2])
    scene = Scene(arm, np.zeros(19), [[1.0, 0.0, 0.0]])
    report = vofabrik.check(scene, traj)
    kinds = {v.kind for v in report.violations}
    assert {ViolationKind.LIMIT, ViolationKind.SELF_COLLISION, ViolationKind.GOAL} <= kinds


def test_moving_obstacle_is_taken_at_its_time():
    arm = snake8()
    # the arm stands still; the sphere arrives at the arm's tip at t = 1 s
    tip = arm.tip(np.zeros(8))
    scene = Scene(
        arm,
        np.zeros(8),
        [tip],
        (Sphere(tip + np.array([0, 0, 0.5]), 0.05, np.array([0, 0, -0.5])),),
    )
    still = Trajectory(arm.joint_names, np.zeros((8, 8)), 0.2 * np.arange(8))
    report = vofabrik.check(scene, still)
    assert any(v.kind is ViolationKind.COLLISION for v in report.violations)
    short = Trajectory(arm.joint_names, np.zeros((3, 8)), 0.2 * np.arange(3))
    assert vofabrik.check(scene, short).ok


def test_progress_counts_the_configurations_checked():
    arm = snake8()
    q1 = np.zeros(8)
    q1[0] = 1.0
    scene = Scene(arm, np.zeros(8), [arm.tip(q1)], (Sphere([0.5, 0.6, 0.0], 0.1),))
    seen: list[tuple[int, int | None]] = []
    report = vofabrik.check(scene, straight_swing(arm, q1, 20), progress=lambda *a: seen.append(a))
    assert report.samples > 256  # enough for the calls along the way and the one at the end
    assert seen[-1] == (report.samples, report.samples)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen) and len(seen) >= 2

"""The built-in robots and the immutable model."""

from __future__ import annotations

import math

import numpy as np
import pytest

import vofabrik
from fcl_ref import self_clearance


def test_float_arm_layout(arm):
    assert arm.n_joints == 19
    assert arm.joint_names == tuple(f"joint_{k}" for k in range(1, 20))
    np.testing.assert_allclose(arm.link_lengths, 0.15)
    np.testing.assert_allclose(arm.axes[0], [0, 0, 1])  # base yaw
    for k in range(1, 19):  # then pitch, yaw, pitch, ...
        np.testing.assert_allclose(arm.axes[k], [0, 1, 0] if k % 2 == 1 else [0, 0, 1])
    assert arm.upper[0] == pytest.approx(math.radians(90))
    np.testing.assert_allclose(arm.upper[1:], math.radians(45))
    np.testing.assert_array_equal(arm.lower, -arm.upper)
    np.testing.assert_array_equal(arm.velocity, 1.0)
    np.testing.assert_array_equal(arm.capsules.radius, 0.04)


def test_packaged_urdf_is_the_generated_one():
    text = vofabrik.robots.float_arm_urdf_path().read_text()
    assert text == vofabrik.robots.float_arm_urdf_text()


@pytest.mark.parametrize("pose", ["extended", "wrapped"])
def test_homes_inside_limits_and_free_of_self_collision(arm, pose):
    q = arm.home(pose)
    assert arm.within_limits(q)
    assert self_clearance(arm, q) > 0.05


def test_wrapped_is_compact(arm):
    pts = arm.forward_kinematics(arm.home("wrapped"))
    assert np.linalg.norm(pts, axis=1).max() < 1.0  # the straight arm is 2.85 m


def test_unknown_home_lists_choices(arm):
    with pytest.raises(vofabrik.UnknownNameError, match="extended"):
        arm.home("curled")


def test_model_is_immutable(arm):
    with pytest.raises(ValueError):
        arm.lower[0] = 0.0
    with pytest.raises(AttributeError):
        arm.name = "x"  # type: ignore[misc]
    with pytest.raises(TypeError):
        arm.homes["new"] = np.zeros(19)  # type: ignore[index]
    q = arm.home("extended")
    q[0] = 1.0  # a copy: the model keeps its own
    assert arm.home("extended")[0] == 0.0


def test_snake_generator_parameters():
    s = vofabrik.robots.snake(8, link_length=0.1, link_radius=0.02, limit=0.5, velocity=2.0)
    assert s.n_joints == 8
    assert s.reach == pytest.approx(0.8)
    np.testing.assert_array_equal(s.upper, 0.5)
    np.testing.assert_array_equal(s.velocity, 2.0)
    with pytest.raises(vofabrik.InvalidInputError, match="link_radius"):
        vofabrik.robots.snake(3, link_radius=-0.1)
    with pytest.raises(vofabrik.InvalidInputError, match="n_joints"):
        vofabrik.robots.snake(0)


def test_validate_q_names_the_joint(arm):
    q = arm.home("extended")
    q[4] = 2.0
    with pytest.raises(vofabrik.JointLimitError, match="joint_5") as info:
        arm.validate_q(q, "q0")
    assert info.value.joint == "joint_5" and info.value.value == 2.0
    q[4] = np.nan
    with pytest.raises(vofabrik.InvalidInputError, match="joint_5"):
        arm.validate_q(q)
    with pytest.raises(vofabrik.InvalidInputError, match="shape"):
        arm.validate_q(np.zeros(3))


def test_public_api_is_pinned():
    assert sorted(vofabrik.__all__) == sorted(
        [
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
            "RRT",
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
    )
    for name in vofabrik.__all__:
        assert hasattr(vofabrik, name)
    # the link geometry's former name stays as a deprecated alias
    assert vofabrik.Capsules is vofabrik.LinkCapsules is vofabrik.robot.Capsules
    assert isinstance(vofabrik.robots.float_arm().capsules, vofabrik.Capsules)
    assert callable(vofabrik.check) and callable(vofabrik.plan)

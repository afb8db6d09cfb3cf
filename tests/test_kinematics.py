"""Forward kinematics against Pinocchio, an implementation that shares nothing with ours."""

from __future__ import annotations

import numpy as np
import pytest

import vofabrik
from conftest import DATA

pin = pytest.importorskip("pinocchio")


def pin_points(urdf_path, robot: vofabrik.Robot, q: np.ndarray) -> np.ndarray:
    """Joint origins then the tip, by Pinocchio."""
    model = pin.buildModelFromUrdf(str(urdf_path))
    data = model.createData()
    qp = pin.neutral(model)
    for name, angle in zip(robot.joint_names, q):
        jm = model.joints[model.getJointId(name)]
        if jm.nq == 2:  # continuous: (cos, sin)
            qp[jm.idx_q : jm.idx_q + 2] = [np.cos(angle), np.sin(angle)]
        else:
            qp[jm.idx_q] = angle
    pin.framesForwardKinematics(model, data, qp)
    out = [data.oMi[model.getJointId(name)].translation for name in robot.joint_names]
    out.append(data.oMf[model.getFrameId(robot.tip_link)].translation)
    base = data.oMf[model.getFrameId(robot.base_link)]
    return np.array([base.actInv(x) for x in out])


def random_q(robot: vofabrik.Robot, rng: np.random.Generator, m: int) -> np.ndarray:
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return rng.uniform(lo, hi, size=(m, robot.n_joints))


def test_float_arm_matches_pinocchio(arm, rng):
    path = vofabrik.robots.float_arm_urdf_path()
    for q in random_q(arm, rng, 20):
        np.testing.assert_allclose(
            arm.forward_kinematics(q), pin_points(path, arm, q), atol=1e-9, rtol=0
        )


def test_batch_equals_single(arm, rng):
    qs = random_q(arm, rng, 7)
    batch = arm.forward_kinematics(qs)
    assert batch.shape == (7, arm.n_joints + 1, 3)
    for q, pts in zip(qs, batch):
        np.testing.assert_array_equal(arm.forward_kinematics(q), pts)


def test_extended_is_straight_along_x(arm):
    pts = arm.forward_kinematics(arm.home("extended"))
    np.testing.assert_allclose(pts[:, 0], 0.15 * np.arange(20), atol=1e-12)
    np.testing.assert_allclose(pts[:, 1:], 0.0, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_random_snakes_match_pinocchio(tmp_path, seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 30))
    axes = [str(a) for a in rng.choice(["yaw", "pitch", "roll"], size=n)]
    text = vofabrik.robots.snake_urdf(
        n,
        link_length=float(rng.uniform(0.02, 0.5)),
        link_radius=0.01,
        limit=rng.uniform(0.1, 3.0, size=n),
        axes=axes,
    )
    path = tmp_path / "snake.urdf"
    path.write_text(text)
    robot = vofabrik.Robot.from_urdf(path)
    for q in random_q(robot, rng, 10):
        np.testing.assert_allclose(
            robot.forward_kinematics(q), pin_points(path, robot, q), atol=1e-9, rtol=0
        )


def test_offset_tilted_axes_fixed_and_continuous_match_pinocchio(rng):
    path = DATA / "tilted.urdf"
    robot = vofabrik.Robot.from_urdf(path)
    assert robot.joint_names == ("j1", "j2", "j3", "j4")
    assert robot.base_link == "world" and robot.tip_link == "tool"
    assert np.isinf(robot.lower[1]) and np.isinf(robot.upper[1])  # continuous
    assert robot.velocity[0] == 2.0 and np.isinf(robot.velocity[2])  # velocity="0": not given
    for q in random_q(robot, rng, 20):
        np.testing.assert_allclose(
            robot.forward_kinematics(q), pin_points(path, robot, q), atol=1e-9, rtol=0
        )


def test_sub_chain_between_named_links(rng):
    path = DATA / "tilted.urdf"
    robot = vofabrik.Robot.from_urdf(path, base_link="mount", tip_link="c")
    assert robot.joint_names == ("j1", "j2", "j3")
    for q in random_q(robot, rng, 5):
        np.testing.assert_allclose(
            robot.forward_kinematics(q), pin_points(path, robot, q), atol=1e-9, rtol=0
        )


def test_capsules_cover_the_urdf_shapes():
    robot = vofabrik.Robot.from_urdf(DATA / "tilted.urdf")
    # mount box (frame 0), a cylinder, b sphere, c cylinder
    assert len(robot.capsules) == 4
    np.testing.assert_array_equal(robot.capsules.frame, [0, 1, 2, 3])
    # box 0.1^3: capsule along one side, radius the half-diagonal of the others
    assert robot.capsules.radius[0] == pytest.approx(np.hypot(0.05, 0.05))
    # the sphere is a capsule of zero length
    np.testing.assert_allclose(robot.capsules.a[2], robot.capsules.b[2])
    assert robot.capsules.radius[2] == pytest.approx(0.04)
    # a cylinder of length 0.2 along z from z=0 to z=0.2 in link a
    np.testing.assert_allclose(
        sorted([robot.capsules.a[1][2], robot.capsules.b[1][2]]), [0.0, 0.2], atol=1e-12
    )


def test_float_arm_capsules_are_the_links(arm):
    a, b, r = arm.capsules_world(arm.home("wrapped"))
    pts = arm.forward_kinematics(arm.home("wrapped"))
    np.testing.assert_allclose(a, pts[:-1], atol=1e-9)
    np.testing.assert_allclose(b, pts[1:], atol=1e-9)
    np.testing.assert_array_equal(r, 0.04)

"""Industrial arms: the 7-joint ``panda`` and the 6-joint ``six_axis`` (spherical wrist).

Their models against Pinocchio, IK success on seeded reachable targets with and without
obstacles, the planner on a small scene per arm with every trajectory checked by FCL, and
determinism. The rates asserted are the ones measured (see ``docs/arms.md``), less a little for
the smaller samples here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import vofabrik
from vofabrik.ik import fabrik
from vofabrik.safety import configuration as safety
from vofabrik.scene import Box, Scene, Sphere
from vofabrik.trajectory import GoalStatus

pin = pytest.importorskip("pinocchio")
pytest.importorskip("coal")

from fcl_ref import self_clearance  # noqa: E402

ARMS = ("panda", "six_axis")
MARGIN = 0.01


@pytest.fixture(scope="module", params=ARMS)
def arm(request) -> vofabrik.Robot:
    return getattr(vofabrik.robots, request.param)()


NO_CENTERS = np.zeros((0, 3))
NO_RADII = np.zeros(0)


def _clearance(r, q, centers=NO_CENTERS, radii=NO_RADII) -> float:
    c = r.capsules
    return float(
        safety.clearance(
            r.origins, r.axes, c.frame, c.a, c.b, c.radius, r.self_check, q, centers, radii, np.inf
        )[0]
    )


def _free(r, count, seed, centers=NO_CENTERS, radii=NO_RADII) -> np.ndarray:
    """Seeded random in-limit configurations clear of the arm itself and the spheres by 1.5 cm."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while len(out) < count:
        q = rng.uniform(r.lower, r.upper)
        if _clearance(r, q, centers, radii) >= 1.5 * MARGIN:
            out.append(q)
    return np.array(out)


def _fcl_clear(scene: Scene, q: np.ndarray) -> bool:
    """The independent check of one configuration: limits, clearance to obstacles and itself."""
    s = Scene(scene.robot, q, [scene.robot.tip(q)], scene.obstacles, margin=scene.margin)
    traj = vofabrik.Trajectory(scene.robot.joint_names, q[None], np.zeros(1))
    return bool(vofabrik.check(s, traj).ok)


# ---- the models -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ARMS)
def test_packaged_urdf_is_the_generated_one(name):
    text = getattr(vofabrik.robots, f"{name}_urdf_path")().read_text()
    assert text == getattr(vofabrik.robots, f"{name}_urdf_text")()


def test_forward_kinematics_agrees_with_pinocchio(arm):
    model = pin.buildModelFromXML(arm.urdf)
    data = model.createData()
    ids = [model.getJointId(n) for n in arm.joint_names]
    tip = model.getFrameId(arm.tip_link)
    for q in np.random.default_rng(3).uniform(arm.lower, arm.upper, (20, arm.n_joints)):
        pin.framesForwardKinematics(model, data, q)
        ref = [data.oMi[j].translation for j in ids] + [data.oMf[tip].translation]
        np.testing.assert_allclose(arm.forward_kinematics(q), np.array(ref), atol=1e-12)


def test_panda_has_the_published_parameters():
    p = vofabrik.robots.panda()
    assert p.n_joints == 7
    np.testing.assert_allclose(
        p.lower, [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
    )
    np.testing.assert_allclose(p.upper, [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    np.testing.assert_allclose(p.velocity, [2.175] * 4 + [2.61] * 3)
    # Franka's "ready" pose puts the flange 0.307 m ahead at 0.590 m height
    np.testing.assert_allclose(p.tip(p.home("ready")), [0.30689, 0.0, 0.59028], atol=1e-5)
    # the shoulder (joints 1, 2) and the wrist (joints 5, 6) have coincident origins
    pts = p.forward_kinematics(p.home("ready"))
    assert np.linalg.norm(pts[0] - pts[1]) < 1e-12 and np.linalg.norm(pts[4] - pts[5]) < 1e-12


def test_six_axis_has_a_spherical_wrist():
    r = vofabrik.robots.six_axis()
    assert r.n_joints == 6
    np.testing.assert_allclose(np.degrees(r.upper), [165, 110, 70, 160, 120, 400])
    np.testing.assert_allclose(np.degrees(r.lower), [-165, -110, -110, -160, -120, -400])
    np.testing.assert_allclose(np.degrees(r.velocity), [250, 250, 250, 320, 320, 420])
    for q in np.random.default_rng(4).uniform(r.lower, r.upper, (10, 6)):
        f = r.frames(q)
        centre = f[5, :3, 3]  # joint 5's origin
        for j in (3, 4, 5):  # the axes of joints 4, 5 and 6 pass through the wrist centre
            o, a = f[j + 1, :3, 3], f[j + 1, :3, :3] @ r.axes[j]
            off = (centre - o) - ((centre - o) @ a) * a
            assert np.linalg.norm(off) < 1e-12
        assert np.linalg.norm(r.tip(q) - centre) == pytest.approx(0.072)


def test_homes_are_clear_of_self_collision(arm):
    for name in arm.homes:
        q = arm.home(name)
        assert arm.within_limits(q)
        assert self_clearance(arm, q) > MARGIN


@pytest.mark.parametrize("name", ARMS)
def test_built_in_robot_names_in_scene_files(tmp_path, name):
    f = tmp_path / "s.yaml"
    f.write_text(f"robot: {name}\nstart: ready\ngoals: [[0.3, 0.2, 0.5]]\n")
    scene = vofabrik.load_scene(str(f))
    assert scene.robot.name == name and scene.robot_ref == name
    np.testing.assert_array_equal(scene.start, scene.robot.home("ready"))


# ---- IK -----------------------------------------------------------------------------------------


def test_ik_success_on_random_reachable_targets(arm):
    q0 = arm.home("ready")
    targets = arm.forward_kinematics(_free(arm, 60, 11))[:, -1]
    batch = vofabrik.solve_ik_batch(arm, targets, q0)
    assert np.all((batch.q >= arm.lower) & (batch.q <= arm.upper))
    tips = arm.forward_kinematics(np.array(batch.q))[:, -1]
    np.testing.assert_allclose(np.linalg.norm(tips - targets, axis=1), batch.residual)
    # measured on 200 targets: 99 % (panda) and 98 % (six_axis) converge to 0.1 mm
    assert np.mean(batch.converged) >= 0.95
    assert np.mean(batch.residual <= 1e-3) >= 0.95


def test_textbook_fabrik_pull_does_not_move_these_arms(arm):
    """Pulling each joint by its next node only: zero-length links and roll joints leave the
    next node fixed, so FABRIK's textbook forward pass converges nowhere (docs/arms.md)."""
    q0 = arm.home("ready")
    targets = arm.forward_kinematics(_free(arm, 20, 12))[:, -1]
    reached = 0
    for t in targets:
        _, _, res = fabrik.limited_solve(
            arm.origins, arm.axes, arm.lower, arm.upper, q0, t, 1e-4, 500, 50, 1, 0.0
        )
        reached += res <= 1e-3
    assert reached == 0
    assert np.mean(vofabrik.solve_ik_batch(arm, targets, q0).converged) >= 0.9


def test_full_orientation_targets(arm):
    """Full-pose targets with the orientation IK (extended FABRIK): results inside the limits,
    statuses honest; measured 78 % (panda) and 67 % (six_axis) of 60 targets converge."""
    from vofabrik.goal import quaternion_from_matrix, rotation_angle

    q0 = arm.home("ready")
    reached = 0
    for q in _free(arm, 20, 14):
        F = arm.frames(q)[-1]
        res = vofabrik.solve_ik(arm, F[:3, 3], q0, orientation=quaternion_from_matrix(F[:3, :3]))
        assert arm.within_limits(res.q)
        G = arm.frames(res.q)[-1]
        assert res.angle_error == pytest.approx(rotation_angle(G[:3, :3], F[:3, :3]), abs=1e-6)
        if res.converged:
            assert res.residual <= 1e-4 and res.angle_error <= 0.05
            reached += 1
    assert reached >= 10


def _spheres(arm):
    c = np.array([[0.45, 0.30, 0.35], [-0.30, 0.40, 0.55], [0.10, -0.45, 0.25], [0.35, -0.2, 0.8]])
    return c * arm.reach, np.array([0.08, 0.06, 0.07, 0.06])


def test_ik_among_obstacles_is_clear_by_fcl(arm):
    centers, radii = _spheres(arm)
    obstacles = tuple(Sphere(c, float(r)) for c, r in zip(centers, radii))
    q0 = arm.home("ready")
    scene = Scene(arm, q0, [arm.tip(q0)], obstacles, margin=MARGIN)
    targets = arm.forward_kinematics(_free(arm, 30, 13, centers, radii))[:, -1]
    batch = vofabrik.solve_ik_batch(arm, targets, q0, scene=scene)
    assert np.all((batch.q >= arm.lower) & (batch.q <= arm.upper))
    assert np.all(batch.clearance >= MARGIN)
    for q in batch.q:  # every answer, converged or not, is clear by the independent check
        assert _fcl_clear(scene, np.array(q))
    # measured on 200 targets (docs/arms.md): panda 95.5 %, six_axis 97 %
    assert np.mean(batch.residual <= 1e-3) >= 0.85


# ---- the planner --------------------------------------------------------------------------------


def _scenes(arm) -> list[Scene]:
    q0 = arm.home("ready")
    if arm.name == "panda":
        swing = Scene(
            arm, q0, [[0.0, 0.5, 0.5], [-0.3, 0.3, 0.6]], (Sphere([0.25, 0.3, 0.6], 0.08),)
        )
        shelf = Scene(
            arm,
            q0,
            [[0.5, 0.25, 0.40], [0.5, -0.25, 0.40]],
            (Box([0.55, 0.0, 0.15], [0.3, 0.8, 0.3]),),
        )
    else:
        swing = Scene(
            arm, q0, [[0.0, 0.4, 0.5], [-0.2, 0.3, 0.4]], (Sphere([0.2, 0.25, 0.55], 0.06),)
        )
        shelf = Scene(
            arm,
            q0,
            [[0.4, 0.2, 0.36], [0.4, -0.2, 0.36]],
            (Box([0.45, 0.0, 0.15], [0.2, 0.6, 0.3]),),
        )
    return [swing, shelf]


@pytest.mark.parametrize("solver", ["auto", "vo-fabrik"])
def test_planner_scenes_pass_the_fcl_check(arm, solver):
    for scene in _scenes(arm):
        traj = vofabrik.plan(scene, solver=solver)
        assert [g.status for g in traj.goals] == [GoalStatus.REACHED] * len(scene.goals)
        report = vofabrik.check(scene, traj)
        assert report.ok, report.summary()
        assert report.min_obstacle_clearance >= scene.margin
        assert report.min_self_clearance >= scene.margin
        if solver == "vo-fabrik":
            # the scene's obstacle is in the way: VO-FABRIK's arm passes within 5 cm of it
            # (the default's keeps 3-9 cm: it bends the whole arm at once)
            assert report.min_obstacle_clearance < 0.05
        speed = np.abs(np.diff(traj.positions, axis=0)) / scene.time_step
        assert np.all(speed <= arm.velocity)


def test_planner_is_deterministic(arm):
    scene = _scenes(arm)[0]
    one, two = vofabrik.plan(scene), vofabrik.plan(scene)
    np.testing.assert_array_equal(one.positions, two.positions)
    assert [g.status for g in one.goals] == [g.status for g in two.goals]


def test_tip_berth_scales_with_the_last_link():
    from vofabrik.planning.run import Run
    from vofabrik.planning.settings import BERTH

    for name, last in (("panda", 0.107), ("six_axis", 0.072)):
        arm = getattr(vofabrik.robots, name)()
        run = Run(Scene(arm, arm.home("ready"), [[0.3, 0.2, 0.5]]), 0.002)
        assert run.berth == pytest.approx(BERTH * last)
    snake = vofabrik.robots.float_arm()
    run = Run(Scene(snake, np.zeros(19), [[2.0, 0.0, 0.0]]), 0.002)
    assert run.berth == BERTH * 0.15  # every snake link: the same as the longest
    assert math.isclose(run.berth, 0.075)

"""Adversarial scenes: each has an expected status or error, and every trajectory is checked.

Already covered elsewhere (not repeated): goal inside a sphere and goal beyond reach on the 8-joint
snake, start in self-collision and in an obstacle through the API (tests/test_planner.py), the
scene file's field errors (tests/test_scene_file.py), the URDF's (tests/test_urdf_errors.py).
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
import strategies as S
import tally

import vofabrik
from vofabrik import GoalStatus, InvalidInputError, JointLimitError, UrdfError
from vofabrik.errors import AllowedCollisionWarning
from vofabrik.planning.settings import RESOLUTION
from vofabrik.scene import Box, Capsule, Mesh, PointCloud, Scene, Sphere
from vofabrik.scene.scene import start_clearance

pytest.importorskip("coal")
pytest.importorskip("pinocchio")


def snake(n: int = 6, **kw) -> vofabrik.Robot:
    kw.setdefault("link_length", 0.15)
    kw.setdefault("link_radius", 0.03)
    return vofabrik.robots.snake(n, **kw)


def planned(scene: Scene, *, twice: bool = False):
    """Plan and check (tally.verify_plan); the trajectory."""
    return tally.verify_plan(scene, twice=twice)


def statuses(traj) -> list[GoalStatus]:
    return [g.status for g in traj.goals]


# ---- goals ------------------------------------------------------------------------------------


def test_goal_inside_a_box_is_unreachable_and_the_next_goal_is_still_planned():
    arm = snake()
    box = Box([0.7, 0.4, 0.0], [0.2, 0.2, 0.2])
    traj = planned(Scene(arm, np.zeros(6), [[0.7, 0.4, 0.0], [0.85, 0.1, 0.0]], (box,)))
    assert statuses(traj) == [GoalStatus.UNREACHABLE, GoalStatus.REACHED]
    assert traj.goals[0].steps == 0


def test_goal_within_the_margin_of_a_sphere_surface_is_unreachable():
    arm = snake()
    sphere = Sphere([0.7, 0.4, 0.0], 0.1)
    tip_r = 0.03
    # the tip's centre 1 cm off the surface: its capsule would be inside the margin (3 cm + 1 cm)
    goal = np.array([0.7, 0.4 - 0.1 - 0.01, 0.0])
    traj = planned(Scene(arm, np.zeros(6), [goal], (sphere,), margin=tip_r))
    assert statuses(traj) == [GoalStatus.UNREACHABLE]


def test_goal_inside_a_moving_sphere_at_time_zero_is_planned_safely():
    arm = snake()
    # the sphere sits on the goal at t = 0 and moves off; the goal may or may not be reached,
    # but no point or sub-step comes closer than the margin
    sphere = Sphere([0.85, 0.1, 0.0], 0.03, [0.0, 0.0, 0.1])
    traj = planned(Scene(arm, np.zeros(6), [[0.85, 0.1, 0.0]], (sphere,), max_steps=40))
    assert statuses(traj)[0] in (GoalStatus.REACHED, GoalStatus.BLOCKED, GoalStatus.OUT_OF_STEPS)


def test_goal_just_beyond_reach_is_unreachable_just_inside_is_tried():
    arm = snake(4, link_length=0.1)
    reach, tol = arm.reach, 0.005
    beyond = [reach + tol + 1e-9, 0.0, 0.0]
    inside = [reach * math.cos(0.05), reach * math.sin(0.05), 0.0]
    traj = planned(Scene(arm, np.zeros(4), [beyond, inside], tolerance=tol, max_steps=30))
    assert traj.goals[0].status is GoalStatus.UNREACHABLE
    assert traj.goals[1].status is not GoalStatus.UNREACHABLE


def test_goal_at_the_base_is_planned_safely():
    arm = snake()
    traj = planned(Scene(arm, np.zeros(6), [[0.0, 0.0, 0.0]], max_steps=10))
    # the arm cannot put its tip into its own base: never reached, never a collision
    assert traj.goals[0].status is not GoalStatus.REACHED


# ---- start ------------------------------------------------------------------------------------


def test_obstacle_covering_the_base_is_a_start_collision_error():
    arm = snake()
    for ob in (Sphere([0.0, 0.0, 0.0], 0.2), Box([0.0, 0.0, 0.0], [0.5, 0.5, 0.5])):
        with pytest.raises(InvalidInputError, match=r"start.*collision.*obstacles\[0\]"):
            vofabrik.plan(Scene(arm, np.zeros(6), [[0.5, 0.3, 0.0]], (ob,)))


def test_box_enclosing_the_whole_arm_is_a_start_collision_error():
    arm = snake()
    box = Box([0.0, 0.0, 0.0], [5.0, 5.0, 5.0], cell=0.5)
    with pytest.raises(InvalidInputError, match="collision"):
        vofabrik.plan(Scene(arm, np.zeros(6), [[0.5, 0.3, 0.0]], (box,)))


def test_start_in_a_moving_sphere_at_time_zero_is_an_error():
    arm = snake()
    sphere = Sphere([0.5, 0.0, 0.0], 0.05, [0.0, 1.0, 0.0])  # leaves at once, but is there at 0
    with pytest.raises(InvalidInputError, match="collision"):
        vofabrik.plan(Scene(arm, np.zeros(6), [[0.5, 0.3, 0.0]], (sphere,)))


def test_start_one_ulp_outside_a_limit_is_refused():
    arm = snake()
    for j, bound, way in ((0, arm.upper[0], np.inf), (3, arm.lower[3], -np.inf)):
        q = np.zeros(6)
        q[j] = np.nextafter(bound, way)
        with pytest.raises(JointLimitError, match=f"joint_{j + 1}"):
            Scene(arm, q, [[0.5, 0.3, 0.0]])


def test_start_exactly_at_the_limits_plans_inside_them():
    arm = snake(6, limit=0.3)
    q = np.array([0.3, -0.3, 0.3, -0.3, 0.3, -0.3])  # every joint at a limit
    traj = planned(Scene(arm, q, [arm.tip(np.zeros(6))], max_steps=20))
    assert np.all(traj.positions >= arm.lower) and np.all(traj.positions <= arm.upper)
    assert np.any(traj.positions == arm.upper) and np.any(traj.positions == arm.lower)


# ---- moving spheres ---------------------------------------------------------------------------


def _stuck_arm(yaw_limit: float) -> vofabrik.Robot:
    """4 joints: a yaw at the base (limited to ±yaw_limit), then three free pitch joints."""
    return vofabrik.robots.snake(
        4,
        link_length=0.15,
        link_radius=0.02,
        limit=[yaw_limit, 1.0, 1.0, 1.0],
        axes=["yaw", "pitch", "pitch", "pitch"],
    )


def _incoming(arm, max_speed: float) -> Scene:
    # the goal is off to the side where the locked yaw cannot go: the arm stands still (holds)
    # until the sphere, coming at its tip along -y at 0.1 m/s, arrives (contact at t = 3.3 s)
    sphere = Sphere([0.55, 0.4, 0.0], 0.04, [0.0, -0.1, 0.0])
    return Scene(
        arm,
        np.zeros(4),
        [[0.3, 0.3, 0.0], [0.6, 0.0, 0.1]],
        (sphere,),
        max_speed=max_speed,
        max_steps=60,
    )


CONTACT = (0.4 - 0.04 - 0.02 - 0.01) / 0.1  # sphere surface at the margin of the still arm [s]


def test_sphere_moving_into_a_still_arm_it_can_dodge():
    arm = _stuck_arm(1e-3)
    scene = _incoming(arm, max_speed=0.5)
    traj = planned(scene)
    assert traj.times[-1] > CONTACT + 1.0  # the run went on past the contact: it moved away
    tips = arm.forward_kinematics(traj.positions)[:, -1]
    assert np.abs(tips[:, 2]).max() > 0.04  # out of the sphere's way (its radius 0.04)


def test_sphere_moving_into_an_arm_that_cannot_move_is_reported():
    stiff = vofabrik.robots.snake(3, link_length=0.15, link_radius=0.02, limit=0.01)
    sphere = Sphere([0.3, 0.45, 0.0], 0.05, [0.0, -0.1, 0.0])
    scene = Scene(stiff, np.zeros(3), [[0.0, 0.4, 0.0], [0.3, 0.1, 0.0]], (sphere,), max_steps=100)
    traj = planned(scene)
    assert statuses(traj) == [GoalStatus.BLOCKED, GoalStatus.SKIPPED]
    contact = (0.45 - 0.05 - 0.02 - 0.01) / 0.1
    assert traj.times[-1] < contact  # the run ended while the arm was still clear


def test_sphere_faster_than_the_tip_is_reported_not_hit():
    arm = _stuck_arm(1e-3)
    traj = planned(_incoming(arm, max_speed=0.1))
    assert GoalStatus.BLOCKED in statuses(traj)
    assert traj.times[-1] < CONTACT


# ---- exactly at the margin --------------------------------------------------------------------

# binary fractions: every distance below is exact in floating point
_R, _M, _S = 0.03125, 0.015625, 0.0625


def _touching(margin: float) -> Scene:
    arm = snake(6, link_length=0.125, link_radius=_R)
    sphere = Sphere([0.3125, _R + _M + _S, 0.0], _S)  # its surface exactly `_M` above link 3
    return Scene(arm, np.zeros(6), [[0.7, -0.1, 0.0]], (sphere,), margin=margin, max_steps=30)


def test_start_exactly_at_the_margin_is_accepted_and_kept():
    scene = _touching(_M)
    assert start_clearance(scene)[0] == _M
    traj = planned(scene)
    report = vofabrik.check(scene, traj)
    assert report.min_obstacle_clearance >= _M


def test_start_one_ulp_inside_the_margin_is_refused():
    with pytest.raises(InvalidInputError, match="collision"):
        vofabrik.plan(_touching(np.nextafter(_M, 1.0)))


@pytest.mark.parametrize("above", [0.0, 2.0**-11, 2.0**-10, 1.5e-3])
def test_start_at_the_margin_can_move_away(above):
    # the start is `above` clear of the margin, inside the band [margin, margin + RESOLUTION)
    # where the motion check holds each pair at the margin instead of margin + RESOLUTION / 2
    scene = _touching(_M - above)
    assert start_clearance(scene)[0] == _M
    traj = planned(scene)  # every point and sub-step checked with FCL
    assert len(traj.positions) > 1  # the goal lies away from the sphere
    assert traj.steps[0].status is not vofabrik.StepStatus.HELD
    assert traj.steps[0].clearance >= scene.margin
    assert traj.steps[1].clearance >= scene.margin + RESOLUTION  # out of it


def test_touching_at_zero_margin_is_accepted_and_safe():
    scene = _touching(0.0)
    sphere = Sphere([0.3125, _R + _S, 0.0], _S)  # touching the link itself
    scene = Scene(scene.robot, scene.start, scene.goals, (sphere,), margin=0.0, max_steps=10)
    assert start_clearance(scene)[0] == 0.0
    planned(scene)


# ---- link sizes -------------------------------------------------------------------------------


def _spec(lengths, radius=0.01, axes=None) -> S.SnakeSpec:
    axes = axes or [(0.0, 0.0, 1.0) if k % 2 == 0 else (0.0, 1.0, 0.0) for k in range(len(lengths))]
    return S.SnakeSpec(
        tuple(
            S.JointSpec(a, (0.0, 0.0), (0.0, 0.0, 0.0), length, radius, -0.8, 0.8, 1.0)
            for a, length in zip(axes, lengths)
        )
    )


def test_zero_length_link_in_the_middle_makes_its_neighbours_touch():
    # links 1 and 3 meet at the joints of the zero-length link 2 but are not adjacent in the
    # chain: in contact in every pose, so (without an SRDF) the pair is reported and not
    # checked, and the plan runs instead of refusing every start
    with pytest.warns(AllowedCollisionWarning, match="'link_1'-'link_3'"):
        robot = S.snake_robot(_spec([0.15, 0.0, 0.15, 0.15]))
    assert robot.link_lengths[1] == 0.0
    assert [(a.link1, a.link2) for a in robot.allowed_collisions] == [("link_1", "link_3")]
    traj = planned(Scene(robot, np.zeros(4), [[0.4, 0.1, 0.0]], max_steps=30))
    assert traj.goals[0].status is not GoalStatus.UNREACHABLE


def test_zero_length_last_link():
    robot = S.snake_robot(_spec([0.15, 0.15, 0.15, 0.0]))
    assert robot.link_lengths[-1] == 0.0
    goal = robot.tip(np.array([0.2, 0.1, -0.1, 0.2]))
    traj = planned(Scene(robot, np.zeros(4), [goal], max_steps=30))
    assert traj.goals[0].status is not GoalStatus.UNREACHABLE


def test_all_links_zero_length():
    robot = S.snake_robot(_spec([0.0, 0.0, 0.0], radius=0.0))
    assert robot.reach == 0.0
    traj = planned(Scene(robot, np.zeros(3), [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]], margin=0.0))
    assert statuses(traj) == [GoalStatus.REACHED, GoalStatus.UNREACHABLE]


def test_huge_links():
    big = snake(4, link_length=100.0, link_radius=1.0)
    traj = planned(Scene(big, np.zeros(4), [[390.0, 10.0, 0.0]], max_steps=3, max_speed=10.0))
    assert traj.goals[0].status is GoalStatus.OUT_OF_STEPS
    assert len(traj.positions) == 4


def test_tiny_links_below_the_planner_resolution_are_reported_blocked():
    tiny = snake(4, link_length=1e-4, link_radius=1e-5)
    scene = Scene(tiny, np.zeros(4), [[3e-4, 1e-4, 0.0]], tolerance=1e-5, margin=0.0)
    traj = planned(scene)
    assert statuses(traj) == [GoalStatus.BLOCKED]  # 2 mm motion resolution > the arm itself


# ---- how many obstacles -----------------------------------------------------------------------


def test_no_obstacles():
    arm = snake()
    traj = planned(Scene(arm, np.zeros(6), [[0.8, 0.2, 0.1]], (), max_steps=40), twice=True)
    assert statuses(traj) == [GoalStatus.REACHED]


def _shell(n: int, seed: int = 6) -> np.ndarray:
    """``n`` points between 1.2 and 2 m from the origin (beyond the 6-joint snake's 0.9 m)."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    return d * rng.uniform(1.2, 2.0, size=(n, 1))


def test_100000_obstacles_as_one_cloud():
    arm = snake()
    cloud = PointCloud(_shell(100_000), radius=0.001, voxel=1e-4)  # a sphere per point
    scene = Scene(arm, np.zeros(6), [[0.86, 0.08, 0.0]], (cloud,), max_steps=6)
    assert len(scene.spheres.radii) == 100_000
    traj = planned(scene)
    assert statuses(traj) == [GoalStatus.REACHED]


@pytest.mark.skipif(not S.SOAK, reason="soak only (VOFABRIK_SOAK=1): ~1 min")
def test_100000_obstacles_as_spheres():
    arm = snake()
    spheres = tuple(Sphere(p, 0.001) for p in _shell(100_000))
    traj = planned(Scene(arm, np.zeros(6), [[0.86, 0.08, 0.0]], spheres, max_steps=6))
    assert statuses(traj) == [GoalStatus.REACHED]


# ---- degenerate axes --------------------------------------------------------------------------


def test_axes_along_the_links_cannot_move_the_tip_and_say_so():
    roll = snake(5, axes=["roll"] * 5)
    traj = planned(Scene(roll, np.zeros(5), [[0.7, 0.1, 0.0]], max_steps=40))
    assert statuses(traj) == [GoalStatus.BLOCKED]
    np.testing.assert_allclose(roll.forward_kinematics(traj.positions)[:, -1, 1:], 0.0, atol=1e-12)


def test_axis_parallel_to_an_offset_link():
    # joint 2's axis lies along link 2 itself, the others are ordinary
    axes = [(0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    robot = S.snake_robot(_spec([0.15] * 4, axes=axes))
    goal = robot.tip(np.array([0.3, 0.5, 0.3, -0.2]))
    planned(Scene(robot, np.zeros(4), [goal], max_steps=30))


@pytest.mark.parametrize(
    ("axis", "match"),
    [
        ("0 0 0", "zero axis"),
        ("0 1e-300 0", "zero axis"),
        ("0 nan 0", "not finite"),
        ("inf 0 0", "not finite"),
        ("0 1", "3 numbers"),
        ("0 1 0 0", "3 numbers"),
    ],
)
def test_degenerate_axis_is_a_urdf_error(axis, match):
    text = vofabrik.robots.snake_urdf(3).replace('<axis xyz="0 1 0"/>', f'<axis xyz="{axis}"/>', 1)
    with pytest.raises(UrdfError, match=match):
        vofabrik.Robot.from_urdf_string(text)


def test_huge_axis_components_are_normalised_not_zeroed():
    text = vofabrik.robots.snake_urdf(3).replace(
        '<axis xyz="0 1 0"/>', '<axis xyz="0 1e308 1e308"/>', 1
    )
    robot = vofabrik.Robot.from_urdf_string(text)
    np.testing.assert_allclose(robot.axes[1], [0.0, math.sqrt(0.5), math.sqrt(0.5)])


# ---- NaN and infinities through the API -------------------------------------------------------

BAD = [math.nan, math.inf, -math.inf]


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize(
    ("what", "make"),
    [
        ("start", lambda a, x: Scene(a, [x] + [0.0] * 5, [[0.5, 0, 0]])),
        ("goals", lambda a, x: Scene(a, np.zeros(6), [[0.5, x, 0]])),
        ("time_step", lambda a, x: Scene(a, np.zeros(6), [[0.5, 0, 0]], time_step=x)),
        ("max_speed", lambda a, x: Scene(a, np.zeros(6), [[0.5, 0, 0]], max_speed=x)),
        ("tolerance", lambda a, x: Scene(a, np.zeros(6), [[0.5, 0, 0]], tolerance=x)),
        ("margin", lambda a, x: Scene(a, np.zeros(6), [[0.5, 0, 0]], margin=x)),
        ("max_steps", lambda a, x: Scene(a, np.zeros(6), [[0.5, 0, 0]], max_steps=x)),
        ("center", lambda a, x: Sphere([x, 0, 0], 0.1)),
        ("radius", lambda a, x: Sphere([1, 0, 0], x)),
        ("velocity", lambda a, x: Sphere([1, 0, 0], 0.1, [0, x, 0])),
        ("size", lambda a, x: Box([1, 0, 0], [0.1, x, 0.1])),
        ("rpy", lambda a, x: Box([1, 0, 0], [0.1, 0.1, 0.1], [x, 0, 0])),
        ("cell", lambda a, x: Box([1, 0, 0], [0.1, 0.1, 0.1], cell=x)),
        ("b", lambda a, x: Capsule([1, 0, 0], [1, x, 0], 0.1)),
        ("points", lambda a, x: PointCloud([[1, 0, 0], [x, 0, 0]], 0.01)),
        ("voxel", lambda a, x: PointCloud([[1, 0, 0]], 0.01, x)),
        ("vertices", lambda a, x: Mesh([[0, 0, 0], [1, 0, 0], [0, x, 0]], [[0, 1, 2]])),
        ("target", lambda a, x: vofabrik.solve_ik(a, [0.5, x, 0.0])),
        ("q", lambda a, x: a.forward_kinematics(np.full((2, 6), x))),
    ],
)
def test_non_finite_value_is_an_error_naming_the_field(what, make, bad):
    tally.bad_input("api")
    arm = snake()
    with pytest.raises(vofabrik.VofabrikError, match=what) as info:
        make(arm, bad)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda a: Sphere([1, 0, 0], -0.1), "radius"),
        (lambda a: Sphere([0, 0, 1e20], 0.1), "within"),
        (lambda a: PointCloud([[0, 0, 0], [2e5, 0, 0]]), "within"),
        (lambda a: Box([0, 0, 0], [1e6, 0.1, 0.1], cell=1e4), "within"),
        (lambda a: Box([1, 0, 0], [0.1, -0.1, 0.1]), "size"),
        (lambda a: Box([1, 0, 0], [1e3, 1e3, 1e3]), "cover"),
        (lambda a: Capsule([0, 0, 0], [1e5, 0, 0], 0.1, cell=1e-3), "cover"),
        (lambda a: Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]]), "faces"),
        (lambda a: Scene(a, np.zeros(6), "abc"), "goals"),
        (lambda a: Scene(a, np.zeros(6), [[0.5, 0, 0]], time_step="fast"), "time_step"),
        (lambda a: Scene(a, np.zeros(6), [[0.5, 0, 0]], max_steps=2.5), "max_steps"),
        (lambda a: Scene(a, np.zeros(6), [[0.5, 0, 0]], ("sphere",)), r"obstacles\[0\]"),
        (lambda a: a.forward_kinematics(np.zeros((2, 5))), "shape"),
        (lambda a: vofabrik.check(_unreadable(a), _still(a)), "Pinocchio"),
        (
            lambda a: vofabrik.check(Scene(a, np.zeros(6), [[0.5, 0, 0]]), _still(a), resolution=0),
            "resolution",
        ),
    ],
)
def test_other_bad_api_values_are_errors(make, match):
    tally.bad_input("api")
    with pytest.raises(vofabrik.VofabrikError, match=match):
        make(snake())


def _unreadable(arm) -> Scene:
    """A scene whose robot carries URDF text that Pinocchio refuses."""
    broken = dataclasses.replace(arm, urdf=arm.urdf.replace('effort="10"', 'effort="nan"'))
    return Scene(broken, np.zeros(6), [[0.5, 0, 0]])


def _still(arm) -> vofabrik.Trajectory:
    return vofabrik.Trajectory(arm.joint_names, np.zeros((2, arm.n_joints)), [0.0, 0.2])


@pytest.mark.parametrize("resolution", [0.0, -0.002, math.nan, math.inf])
def test_plan_refuses_a_bad_resolution(resolution):
    arm = snake()
    with pytest.raises(InvalidInputError, match="resolution"):
        vofabrik.plan(
            Scene(arm, np.zeros(6), [[0.86, 0.08, 0.0]], max_steps=3), resolution=resolution
        )


_GRID = """
import numpy as np
from vofabrik.geometry import grid
centers = np.array({centers!r}, dtype=np.float64)
geo, start, items, cell = grid.build(centers, 0.15)
assert sorted(items.tolist()) == list(range(len(centers))) and start[-1] == len(centers), geo
print("ok")
"""


@pytest.mark.parametrize(
    "centers",
    [
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1e20]],
        [[1e7, 0.0, 0.0], [0.0, 1e7, 0.0], [0.0, 0.0, 1e7]],
        [[0.0, 0.0, 0.0], [0.0, 0.0, 1e300]],
    ],
    ids=["1e20-apart", "1e7-on-three-axes", "1e300-apart"],
)
def test_the_planner_grid_survives_far_apart_spheres(centers):
    p = subprocess.run(
        [sys.executable, "-c", _GRID.format(centers=centers)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr[-800:]

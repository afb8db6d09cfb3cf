"""The cavity-scene generator: same seed, same files; starts clear; goals valid; errors named."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vofabrik.errors import InvalidInputError
from vofabrik.scene import load_scene
from vofabrik.scene.generate import (
    COIL_SELF_CLEARANCE,
    COIL_SPAN,
    GOAL_ROOM,
    LIMIT_GAP,
    Snake,
    cavity_scene,
    coil_self_clearance,
    goal_clearance,
    scene_yaml,
    write_scene,
)
from vofabrik.scene.scene import start_clearance

#: (kind, seed, arguments): drawn snakes and the brief's other arms and cavities.
CASES = [
    ("coil", 3, {}),
    ("coil", 11, {}),
    ("straight", 3, {}),
    ("straight", 8, {}),
    ("coil", 1, {"snake": Snake(14, 0.15, 0.035, math.radians(60))}),
    ("coil", 2, {"snake": Snake(20, 0.11, 0.025, math.radians(50)), "half": 0.45}),
    ("straight", 4, {"snake": Snake(22, 0.1, 0.025, math.radians(45)), "wall_x": 0.7}),
    ("coil", 5, {"snake": Snake(27, 0.08, 0.02, math.radians(65)), "opening": 0.2}),
    ("straight", 6, {"snake": Snake(20, 0.07, 0.016, math.radians(40)), "wall_x": 0.4}),
    ("coil", 7, {"snake": Snake(16, 0.16, 0.035, math.radians(55)), "extras": 4}),
]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{c[1]}-{len(c[2])}")
def made(request):
    kind, seed, kwargs = request.param
    return kind, kwargs, cavity_scene(kind, seed, **kwargs)


def test_same_seed_same_files(tmp_path) -> None:
    a = cavity_scene("coil", 21)
    b = cavity_scene("coil", 21)
    assert scene_yaml(a) == scene_yaml(b)
    pa = write_scene(a, tmp_path / "a")
    pb = write_scene(b, tmp_path / "b")
    assert pa.read_bytes() == pb.read_bytes()
    ref = a.robot_ref
    assert (tmp_path / "a" / ref).read_bytes() == (tmp_path / "b" / ref).read_bytes()
    assert scene_yaml(cavity_scene("coil", 22)) != scene_yaml(a)
    assert scene_yaml(cavity_scene("straight", 21)) != scene_yaml(a)


def test_start_clear(made) -> None:
    kind, _, scene = made
    d, what = start_clearance(scene)
    assert d >= scene.margin, what
    robot = scene.robot
    if kind == "coil":
        assert coil_self_clearance(scene) >= COIL_SELF_CLEARANCE
        assert np.all(np.abs(scene.start) <= robot.upper - LIMIT_GAP + 1e-9)
        p = robot.forward_kinematics(scene.start)
        wall = scene.meta["generator"]["layout"].wall_x
        assert p[:, 0].max() == p[-1, 0] < wall - 0.08  # the tip leads, in front of the wall
        assert p[:, 0].min() >= 0.0 and np.abs(p[:, 1:]).max() <= COIL_SPAN  # compact
    else:
        assert np.all(scene.start == 0.0)


def test_goals_valid(made) -> None:
    kind, _, scene = made
    gen = scene.meta["generator"]
    lay, arm = gen["layout"], gen["snake"]
    assert len(scene.goals) == (5 if kind == "coil" else 3)
    assert np.all(goal_clearance(scene) > arm.radius + scene.margin + GOAL_ROOM)
    cavity = scene.goals[-3:]
    assert np.all(cavity[:, 0] > lay.wall_x + lay.sphere_radius)
    assert np.all(cavity[:, 0] < lay.back_x)
    assert np.all(np.abs(cavity[:, 1:]) < lay.half)
    via = np.array([lay.wall_x, *lay.opening_center])
    assert np.all(np.linalg.norm(via) + np.linalg.norm(cavity - via, axis=1) < arm.reach)
    if kind == "coil":
        assert scene.goals[0, 0] < lay.wall_x < scene.goals[1, 0]
        assert np.allclose(scene.goals[:2, 1:], lay.opening_center)
    else:
        assert np.all(np.hypot(cavity[:, 1], cavity[:, 2]) >= 0.08)


def test_layout(made) -> None:
    kind, kwargs, scene = made
    lay = scene.meta["generator"]["layout"]
    assert 0.17 <= lay.opening <= 0.26 or lay.opening == kwargs.get("opening")
    assert np.all(np.abs(lay.opening_center) <= 0.12 + 1e-12)
    if kind == "straight":
        assert lay.opening_center == (0.0, 0.0)
    c, r = scene.spheres.centers, scene.spheres.radii
    wall = np.isclose(c[:, 0], lay.wall_x) & (r == lay.sphere_radius)
    # nothing of the front wall within the opening's clear square
    inside = np.abs(c[wall, 1:] - lay.opening_center) - r[wall, None]
    assert np.all(inside.max(axis=1) >= lay.opening / 2.0 - 1e-9)


def test_written_file_reads_back(made, tmp_path) -> None:
    _, _, scene = made
    back = load_scene(write_scene(scene, tmp_path))
    assert np.array_equal(back.start, scene.start)
    assert np.array_equal(back.goals, scene.goals)
    assert np.array_equal(back.spheres.centers, scene.spheres.centers)
    assert np.array_equal(back.spheres.radii, scene.spheres.radii)
    assert back.robot.joint_names == scene.robot.joint_names
    assert np.array_equal(back.robot.upper, scene.robot.upper)
    assert (back.time_step, back.max_speed, back.tolerance) == (0.2, 0.1, 0.005)


def test_start_clear_by_fcl(made) -> None:
    pytest.importorskip("coal")
    pytest.importorskip("pinocchio")
    import vofabrik
    from vofabrik.trajectory import Trajectory

    _, _, scene = made
    traj = Trajectory(scene.robot.joint_names, scene.start[None, :], np.zeros(1))
    report = vofabrik.check(scene, traj)
    assert [v for v in report.violations if v.kind.value != "goal"] == []
    assert min(report.min_obstacle_clearance, report.min_self_clearance) >= scene.margin


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: cavity_scene("spiral", 1), "kind"),
        (lambda: cavity_scene("coil", -1), "seed"),
        (lambda: cavity_scene("coil", 1.5), "seed"),
        (lambda: cavity_scene("coil", 1, opening=0.01), "opening"),
        (lambda: cavity_scene("coil", 1, opening=(0.25, 0.2)), "opening"),
        (lambda: cavity_scene("coil", 1, wall_x=float("nan")), "wall_x"),
        (lambda: cavity_scene("coil", 1, wall_x=(0.9, 0.7)), "wall_x"),
        (lambda: cavity_scene("coil", 1, half=0.1), "half"),
        (lambda: cavity_scene("coil", 1, extras=1.5), "extras"),
        (lambda: cavity_scene("coil", 1, extra_radius=-0.1), "extra_radius"),
        (lambda: cavity_scene("coil", 1, margin=-0.01), "margin"),
        (lambda: cavity_scene("coil", 1, tries=0), "tries"),
        (lambda: cavity_scene("coil", 1, snake="snake19"), "snake"),
        (lambda: cavity_scene("straight", 1, snake=Snake(8, 0.1, 0.02, 1.0)), "snake"),
        (lambda: cavity_scene("straight", 1, depth=0.1), "depth"),
        (lambda: Snake(2, 0.1, 0.02, 1.0), "snake.n_joints"),
        (lambda: Snake(12, -0.1, 0.02, 1.0), "snake.link_length"),
        (lambda: Snake(12, 0.1, 0.09, 1.0), "snake.radius"),
        (lambda: Snake(12, 0.1, 0.02, 3.0), "snake.limit"),
    ],
)
def test_bad_arguments_name_the_field(call, field) -> None:
    with pytest.raises(InvalidInputError) as err:
        call()
    assert err.value.field == field

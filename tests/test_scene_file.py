"""The scene file: a good one loads; every bad input names its field."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

import vofabrik
from vofabrik.scene import SceneFileError

GOOD = """
robot: float_arm
start: {joint_1: 0.1}
obstacles:
  - {center: [0.9, 0.5, 0.3], radius: 0.05}
  - {center: [1.2, 0.6, 0.0], radius: 0.04, velocity: [0, -0.05, 0]}
  - {type: box, center: [1.0, -0.6, 0], size: [0.02, 0.3, 0.3]}
  - {type: capsule, a: [2.0, 1.0, 0.5], b: [2.0, 1.0, 0.9], radius: 0.03}
  - {type: points, points: [[2.5, -0.8, 0.4], [2.5, -0.8, 0.45]], radius: 0.02}
goals: [[1.2, 0.0, 0.3], [1.2, 0.0, -0.3]]
time_step: 0.2
max_speed: 0.1
tolerance: 0.005
margin: 0.01
"""


def write(tmp_path, text: str, name: str = "scene.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_good_scene_loads(tmp_path):
    scene = vofabrik.load_scene(write(tmp_path, GOOD))
    assert scene.robot.n_joints == 19
    assert scene.start[0] == 0.1 and np.all(scene.start[1:] == 0.0)
    kinds = [type(o).__name__ for o in scene.obstacles]
    assert kinds == ["Sphere", "Sphere", "Box", "Capsule", "PointCloud"]
    np.testing.assert_array_equal(scene.obstacles[1].velocity, [0, -0.05, 0])
    assert scene.goals.shape == (2, 3)
    assert len(scene.spheres.radii) > 5


def test_builtin_pose_and_urdf_relative_path(tmp_path):
    (tmp_path / "arm.urdf").write_text(vofabrik.robots.snake_urdf(5))
    scene = vofabrik.load_scene(
        write(tmp_path, "robot: arm.urdf\ntip_link: tip\ngoals: [[0.5, 0.2, 0]]\n")
    )
    assert scene.robot.n_joints == 5
    scene = vofabrik.load_scene(write(tmp_path, "start: wrapped\ngoals: [[1, 0, 0]]\n"))
    np.testing.assert_array_equal(scene.start, scene.robot.home("wrapped"))


def test_point_cloud_file(tmp_path):
    np.save(tmp_path / "cloud.npy", np.array([[2.0, 0.5, 0.5], [2.0, 0.52, 0.5]]))
    scene = vofabrik.load_scene(
        write(
            tmp_path,
            """
        obstacles: [{type: points, file: cloud.npy, radius: 0.01, voxel: 0.05}]
        goals: [[1, 0, 0]]
    """,
        )
    )
    assert scene.obstacles[0].points.shape == (2, 3)


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("goals: [[1, 0, 0]]\ncolour: red\n", "colour"),
        (
            "goals: [[1, 0, 0]]\nobstacles: [{center: [1, 0, 0], radius: -0.1}]\n",
            r"obstacles\[0\]\.radius",
        ),
        (
            "goals: [[1, 0, 0]]\nobstacles: [{center: [1, .nan, 0], radius: 0.1}]\n",
            r"obstacles\[0\]\.center\[1\]",
        ),
        (
            "goals: [[1, 0, 0]]\nobstacles: [{center: [1, 0], radius: 0.1}]\n",
            r"obstacles\[0\]\.center",
        ),
        (
            "goals: [[1, 0, 0]]\nobstacles: [{type: cone, center: [1, 0, 0]}]\n",
            r"obstacles\[0\]\.type",
        ),
        (
            "goals: [[1, 0, 0]]\nobstacles: [{center: [1, 0, 0], radius: 0.1, size: 2}]\n",
            r"obstacles\[0\]\.size",
        ),
        (
            "goals: [[1, 0, 0]]\nobstacles: [{type: box, center: [1, 0, 0]}]\n",
            r"obstacles\[0\]\.size",
        ),
        ("goals: [[1, 0, 0]]\nstart: {joint_99: 0.1}\n", "joint_99"),
        ("goals: [[1, 0, 0]]\nstart: {joint_2: 1.5}\n", "start"),
        ("goals: [[1, 0, 0]]\nstart: curled\n", "start"),
        ("goals: [[1, 0, 0]]\nstart: [0, 0]\n", "start"),
        ("goals: [[1, 0, 0]]\ntime_step: -0.2\n", "time_step"),
        ("goals: [[1, 0, 0]]\nmax_speed: fast\n", "max_speed"),
        ("goals: [[1, 0, 0]]\nmargin: .inf\n", "margin"),
        ("goals: [[1, 0, 0]]\nmax_steps: 0\n", "max_steps"),
        ("goals: []\n", "goals"),
        ("goals: [[1, 0]]\n", r"goals\[0\]"),
        ("goals: [[1, 0, 0]]\nrobot: nosuch.urdf\n", "robot"),
        ("goals: [[1, 0, 0]]\nrobot: puma\n", "robot"),
        ("goals: [[1, 0, 0]]\nobstacles: [{center: [0.5, 0, 0], radius: 0.05}]\n", "start"),
        ("- just\n- a list\n", "top level"),
        ("goals: [[1, 0, 0]\n", "YAML"),
    ],
)
def test_bad_input_names_the_field(tmp_path, text, field):
    with pytest.raises(SceneFileError, match=field) as info:
        vofabrik.load_scene(write(tmp_path, text))
    assert str(tmp_path) in str(info.value)
    assert isinstance(info.value, ValueError)


def test_start_in_collision_message(tmp_path):
    text = "goals: [[1, 0, 0]]\nobstacles: [{center: [0.5, 0, 0], radius: 0.05}]\n"
    with pytest.raises(SceneFileError, match=r"collision.*obstacles\[0\]"):
        vofabrik.load_scene(write(tmp_path, text))


def test_missing_file(tmp_path):
    with pytest.raises(SceneFileError, match="cannot read"):
        vofabrik.load_scene(tmp_path / "none.yaml")


def test_builtin_scene_names():
    scene = vofabrik.load_scene("cavity-extended")
    assert scene.name == "cavity-extended" and len(scene.goals) == 4

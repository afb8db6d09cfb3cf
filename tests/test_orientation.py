"""Oriented goals: a tip direction or a full orientation (docs/orientation.md).

Safety claims are checked by the independent FCL + Pinocchio check, which also measures the
angle errors at the reached goals from its own forward kinematics.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import vofabrik
from vofabrik import GoalStatus
from vofabrik.errors import InvalidInputError
from vofabrik.goal import Goal, GoalKind, angle_between, quaternion_from_matrix
from vofabrik.scene import Scene, SceneFileError
from vofabrik.scene.builtin import cavity
from vofabrik.scene.file import scene_from_dict

pytest.importorskip("coal")
pytest.importorskip("pinocchio")


def roll_snake() -> vofabrik.Robot:
    """A 12-joint snake whose last joint rolls the last link about its own axis."""
    axes = [*vofabrik.robots.float_arm_axes(11), "roll"]
    return vofabrik.robots.snake(12, axes=axes, limit=[0.785] * 11 + [3.0])


def assert_checked(scene: Scene, traj) -> vofabrik.safety.fcl.CheckReport:  # type: ignore[name-defined]
    """Every configuration and motion FCL-clear, inside the limits; returns the report."""
    robot = scene.robot
    assert np.all(traj.positions >= robot.lower) and np.all(traj.positions <= robot.upper)
    report = vofabrik.check(scene, traj)
    bad = [v for v in report.violations if v.kind.value != "goal"]
    assert not bad, report.summary()
    assert report.min_obstacle_clearance >= scene.margin
    assert report.min_self_clearance >= scene.margin
    return report


# ---- goals and their validation --------------------------------------------------------------


def test_goal_constructors_normalise_and_classify():
    g = Goal.pointing([2.0, 0.0, 0.0], [0.0, 0.0, -2.0])
    assert g.kind is GoalKind.DIRECTION
    assert np.array_equal(g.direction, [0.0, 0.0, -1.0])
    o = Goal.oriented([2.0, 0.0, 0.0], rpy=[0.0, np.pi / 2, 0.0])
    assert o.kind is GoalKind.ORIENTATION
    assert np.allclose(o.rotation @ [1.0, 0.0, 0.0], [0.0, 0.0, -1.0])
    near_unit = Goal.oriented([0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 1e-4])
    assert abs(np.linalg.norm(near_unit.orientation) - 1.0) < 1e-15
    assert Goal.point([1.0, 2.0, 3.0]).kind is GoalKind.POSITION
    huge = Goal.pointing([0.0, 0.0, 0.0], [1e308, 1e308, 0.0])  # no overflow in the norm
    assert np.allclose(huge.direction, [2**-0.5, 2**-0.5, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"direction": [0.0, 0.0, 0.0]}, "direction"),
        ({"direction": [0.0, float("nan"), 1.0]}, "direction"),
        ({"direction": [1.0, 0.0]}, "direction"),
        ({"orientation": [1.0, 0.0, 0.0, 0.1]}, "orientation"),
        ({"orientation": [0.0, 0.0, 0.0, 0.0]}, "orientation"),
        ({"direction": [1.0, 0.0, 0.0], "orientation": [1.0, 0.0, 0.0, 0.0]}, "direction"),
        ({"direction": [1.0, 0.0, 0.0], "angle_tolerance": 0.0}, "angle_tolerance"),
        ({"direction": [1.0, 0.0, 0.0], "angle_tolerance": 4.0}, "angle_tolerance"),
    ],
)
def test_bad_goal_records_name_the_field(kwargs, field):
    with pytest.raises(InvalidInputError) as err:
        Goal([2.0, 0.0, 0.0], **kwargs)
    assert err.value.field == field


@pytest.mark.parametrize(
    ("entry", "field"),
    [
        ({"position": [2, 0, 0], "direction": [0, 0, 0]}, "goals[1].direction"),
        ({"position": [2, 0, 0], "direction": [0, ".nan", 1]}, "goals[1].direction[1]"),
        ({"position": [2, 0, 0], "orientation": [1, 0, 0, 0.2]}, "goals[1].orientation"),
        ({"position": [2, 0, 0], "orientation": [1, 0, 0]}, "goals[1].orientation"),
        ({"position": [2, 0, 0], "rpy": [0, 1, 0], "direction": [1, 0, 0]}, "goals[1].rpy"),
        ({"position": [2, 0, 0], "angle_tolerance": 0.1}, "goals[1].angle_tolerance"),
        ({"position": [2, 0, 0], "direction": [1, 0, 0], "angle_tolerance": -1}, None),
        ({"direction": [1, 0, 0]}, "goals[1].position"),
        ({"position": [2, 0, 0], "dir": [1, 0, 0]}, "goals[1].dir"),
    ],
)
def test_bad_goal_entries_in_a_scene_file_name_the_field(entry, field):
    if isinstance(entry.get("direction"), list) and ".nan" in entry["direction"]:
        entry = entry | {"direction": [0, float("nan"), 1]}
    data = {"robot": "float_arm", "start": "extended", "goals": [[2.0, 0.0, 0.0], entry]}
    with pytest.raises(SceneFileError) as err:
        scene_from_dict(data)
    assert err.value.field == (field or "goals[1].angle_tolerance")


def test_scene_file_goal_mappings():
    data = {
        "robot": "float_arm",
        "start": "extended",
        "goals": [
            [2.0, 0.0, 0.0],
            {"position": [2.0, 0.2, 0.0], "direction": [0, 0, -3], "angle_tolerance": 0.1},
            {"position": [2.0, 0.0, 0.2], "rpy": [0.0, 0.0, 0.5]},
            {"position": [2.1, 0.0, 0.0]},
        ],
    }
    scene = scene_from_dict(data)
    assert scene.goals.shape == (4, 3)
    assert scene.goal(0) is None and scene.goal(3) is None
    g1, g2 = scene.goal(1), scene.goal(2)
    assert g1 is not None and g2 is not None
    assert np.array_equal(g1.direction, [0.0, 0.0, -1.0]) and g1.angle_tolerance == 0.1
    assert g2.kind is GoalKind.ORIENTATION and g2.angle_tolerance == 0.05
    plain = scene_from_dict(data | {"goals": [[2.0, 0.0, 0.0], {"position": [2.1, 0.0, 0.0]}]})
    assert plain.orientations == ()


# ---- IK --------------------------------------------------------------------------------------


def test_solve_ik_with_a_direction_converges_on_reachable_poses(arm):
    # FABRIK is not complete: about 3 % of such poses stall (docs/orientation.md); 9 of 10 here
    rng = np.random.default_rng(7)
    axis = np.array([1.0, 0.0, 0.0])  # the Float Arm's last link, in its tip frame
    converged = 0
    for _ in range(10):
        F = arm.frames(rng.uniform(arm.lower, arm.upper))
        tip, d = F[-1][:3, 3], F[-1][:3, :3] @ axis
        res = vofabrik.solve_ik(arm, tip, arm.home("extended"), direction=d, tol=1e-3)
        assert arm.within_limits(res.q)
        Fq = arm.frames(res.q)
        assert np.linalg.norm(Fq[-1][:3, 3] - tip) == pytest.approx(res.residual)
        assert angle_between(Fq[-1][:3, :3] @ axis, d) == pytest.approx(res.angle_error)
        if res.converged:
            converged += 1
            assert res.residual <= 1e-3 and res.angle_error <= 0.05
    assert converged >= 9


def test_solve_ik_full_orientation_with_a_roll_joint():
    robot = roll_snake()
    F = robot.frames(np.array([0.3, -0.4, 0.5, 0.2, -0.3, 0.4, 0.1, -0.2, 0.3, 0.5, -0.4, 1.2]))
    goal = Goal.oriented(F[-1][:3, 3], quaternion_from_matrix(F[-1][:3, :3]), angle_tolerance=0.02)
    res = vofabrik.solve_ik(robot, goal, tol=1e-3, max_iter=1000)
    assert res.converged, res
    R = robot.frames(res.q)[-1][:3, :3]
    assert np.arccos(np.clip((np.trace(goal.rotation.T @ R) - 1) / 2, -1, 1)) <= 0.02


def test_solve_ik_position_only_is_unchanged(arm):
    a = vofabrik.solve_ik(arm, [1.8, 0.5, 0.4], arm.home("extended"))
    b = vofabrik.solve_ik(arm, Goal.point([1.8, 0.5, 0.4]), arm.home("extended"))
    assert a.q.tobytes() == b.q.tobytes() and a.angle_error is None


# ---- planning --------------------------------------------------------------------------------


def free_space_scene(arm) -> Scene:
    return Scene(
        arm,
        arm.home("extended"),
        [Goal.pointing([2.4, 0.3, -0.4], [0.0, 0.0, -1.0]), [2.0, 0.0, 0.3]],
    )


@pytest.fixture(scope="module")
def free_space(arm) -> tuple[Scene, vofabrik.Trajectory]:
    scene = free_space_scene(arm)
    return scene, vofabrik.plan(scene)


def test_direction_goal_in_free_space_is_reached_and_checked(free_space):
    scene, traj = free_space
    assert [g.status for g in traj.goals] == [GoalStatus.REACHED, GoalStatus.REACHED]
    report = assert_checked(scene, traj)
    assert report.ok, report.summary()
    assert report.angle_errors[0] is not None and report.angle_errors[0] <= 0.05
    assert report.angle_errors[1] is None
    g0 = traj.goals[0]
    assert g0.direction == (0.0, 0.0, -1.0) and g0.angle_error <= g0.angle_tolerance
    # per-step angle errors on the oriented goal's steps only; the turn is gradual
    ang = [s.angle_error for s in traj.steps if s.goal == 0]
    assert all(a is not None for a in ang)
    assert all(s.angle_error is None for s in traj.steps if s.goal == 1)


def test_same_oriented_scene_twice_is_bit_identical(free_space):
    scene, a = free_space
    b = vofabrik.plan(scene)
    assert a.positions.tobytes() == b.positions.tobytes()
    assert [s.angle_error for s in a.steps] == [s.angle_error for s in b.steps]


def test_camera_looking_down_near_the_cavity_floor():
    scene = dataclasses.replace(
        cavity("extended"),
        # looking down at the floor, 30 degrees off the vertical (straight down stalls at
        # 0.30 rad here: docs/orientation.md)
        goals=[Goal.pointing([2.6, 0.0, -0.3], [0.5, 0.0, -0.866])],
        orientations=(),
    )
    traj = vofabrik.plan(scene)
    assert traj.goals[0].status is GoalStatus.REACHED, traj.goals
    report = assert_checked(scene, traj)
    assert report.ok, report.summary()
    assert report.angle_errors[0] <= 0.05


def test_direction_the_arm_cannot_take_is_a_status_and_nothing_collides():
    # a short stiff snake: the target is within reach, the sideways direction is not
    robot = vofabrik.robots.snake(5, limit=0.2)
    later = robot.forward_kinematics(np.full(5, 0.05))[-1]
    goals = [Goal.pointing([0.45, 0.0, 0.0], [0.0, 1.0, 0.0]), later]
    scene = Scene(robot, np.zeros(5), goals)
    traj = vofabrik.plan(scene)
    assert traj.goals[0].status is GoalStatus.BLOCKED
    assert traj.goals[0].angle_error > 1.0
    assert traj.goals[1].status is GoalStatus.REACHED
    assert_checked(scene, traj)


def test_last_joint_beyond_reach_is_unreachable(arm):
    # the tip at full reach but pointing up: the last joint would have to be beyond reach
    scene = Scene(arm, arm.home("extended"), [Goal.pointing([2.84, 0.0, 0.0], [0, 0, 1])])
    traj = vofabrik.plan(scene)
    assert traj.goals[0].status is GoalStatus.UNREACHABLE
    assert "beyond reach" in traj.goals[0].reason
    assert len(traj.positions) == 1


def test_position_only_goal_records_plan_exactly_as_plain_points(arm):
    plain = Scene(arm, arm.home("extended"), [[2.2, 0.2, 0.1]])
    records = Scene(arm, arm.home("extended"), [Goal.point([2.2, 0.2, 0.1])])
    assert records.orientations == ()
    a, b = vofabrik.plan(plain), vofabrik.plan(records)
    assert a.positions.tobytes() == b.positions.tobytes()
    text = json.dumps(a.to_dict())
    assert "angle_error" not in text and "direction" not in text


def test_trajectory_file_keeps_the_orientation_fields(free_space, tmp_path):
    _, traj = free_space
    path = tmp_path / "t.json"
    traj.to_json(path)
    back = vofabrik.Trajectory.from_json(path)
    assert back.goals == traj.goals
    assert [s.angle_error for s in back.steps] == [s.angle_error for s in traj.steps]
    assert back.positions.tobytes() == traj.positions.tobytes()


def test_full_orientation_with_a_roll_joint_is_planned_and_checked():
    robot = roll_snake()
    F = robot.frames(np.array([0.2, -0.3, 0.3, 0.2, -0.2, 0.3, 0.1, -0.2, 0.2, 0.3, -0.3, 1.0]))
    goal = Goal.oriented(F[-1][:3, 3], quaternion_from_matrix(F[-1][:3, :3]))
    scene = Scene(robot, np.zeros(12), [goal], obstacles=(vofabrik.Sphere([0.9, 0.35, 0.2], 0.1),))
    traj = vofabrik.plan(scene)
    assert traj.goals[0].status is GoalStatus.REACHED, traj.goals
    report = assert_checked(scene, traj)
    assert report.ok and report.angle_errors[0] <= goal.angle_tolerance


def test_the_check_measures_the_angle_itself(arm, free_space):
    _, traj = free_space
    # the same positions judged against a goal looking elsewhere: not reached, says the check
    other = Scene(
        arm,
        arm.home("extended"),
        [Goal.pointing([2.4, 0.3, -0.4], [0.0, 1.0, 0.0]), [2.0, 0.0, 0.3]],
    )
    report = vofabrik.check(other, traj)
    assert not report.ok and report.goals_reached == (False, True)
    assert report.angle_errors[0] > 0.5  # the smallest along the whole trajectory
    assert any("claimed reached" in v.detail for v in report.violations)


def test_orientation_benchmark_smoke():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import orientation_bench

    assert orientation_bench.main(["--smoke"]) == 0


def test_cli_plan_and_check_an_oriented_scene_file(tmp_path, capsys):
    from pathlib import Path

    from vofabrik.cli import main

    example = Path(__file__).resolve().parent.parent / "examples" / "look_down.yaml"
    out = tmp_path / "t.json"
    assert main(["plan", str(example), "-o", str(out)]) == 0
    assert "angle error" in capsys.readouterr().out
    assert main(["check", str(example), str(out)]) == 0
    assert "goal angle errors" in capsys.readouterr().out
    assert main(["ik", "2.4,0.3,-0.4", "--direction", "0,0,0"]) == 2
    assert "direction" in capsys.readouterr().err


def test_full_orientation_without_a_roll_joint_is_a_status_the_check_agrees_with(arm):
    # the tip along +x rolled 90 degrees: a pitch/yaw snake can roll only by twisting its bends
    goal = Goal.oriented([2.2, 0.0, 0.0], rpy=[np.pi / 2, 0.0, 0.0])
    scene = Scene(arm, arm.home("extended"), [goal])
    traj = vofabrik.plan(scene)
    status = traj.goals[0].status
    assert status in (GoalStatus.REACHED, GoalStatus.BLOCKED)
    report = assert_checked(scene, traj)
    assert report.goals_reached[0] == (status is GoalStatus.REACHED)
    assert traj.goals[0].angle_error == pytest.approx(report.angle_errors[0], abs=0.02)

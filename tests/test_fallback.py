"""The global fallback (issue 7 part 4): a goal behind a cup that only the fallback reaches."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

import vofabrik
from fcl_ref import capsule_distance, self_clearance
from vofabrik import GoalMethod, GoalStatus, Trajectory
from vofabrik.cli import build_parser, main
from vofabrik.planning.fallback import RRT, Detour, TipPathStatus, plan_tip_path
from vofabrik.robot.collision_model import CollisionModel
from vofabrik.scene import Box, Scene, SceneFileError, Sphere
from vofabrik.scene.file import scene_from_dict

pytest.importorskip("pinocchio")

CUP = Path(__file__).parents[1] / "examples" / "goal_behind_cup.yaml"


def assert_safe(scene: Scene, traj: Trajectory):
    robot = scene.robot
    assert np.all(traj.positions >= robot.lower) and np.all(traj.positions <= robot.upper)
    assert np.all(np.abs(np.diff(traj.positions, axis=0)) <= robot.velocity * scene.time_step)
    report = vofabrik.check(scene, traj)
    assert not report.violations or all(v.kind.value == "goal" for v in report.violations), (
        report.summary()
    )
    assert report.min_obstacle_clearance >= scene.margin
    assert report.min_self_clearance >= scene.margin
    return report


@pytest.fixture(scope="module")
def cup() -> Scene:
    return vofabrik.load_scene(CUP)


@pytest.fixture(scope="module")
def rescued(cup) -> Trajectory:
    return vofabrik.plan(cup, fallback=True)


def test_local_planner_is_blocked_in_the_cup(cup):
    goal, tip = cup.goals[0], cup.robot.tip(cup.start)
    # the straight tip path really crosses the cup's bottom (y = 0.4, |x - 2.65| <= 0.25)
    s = (0.4 - tip[1]) / (goal[1] - tip[1])
    assert abs(tip[0] + s * (goal[0] - tip[0]) - 2.65) < 0.25
    traj = vofabrik.plan(cup)
    g = traj.goals[0]
    assert g.status is GoalStatus.BLOCKED
    assert g.method is GoalMethod.LOCAL and g.reason == "stalled"
    assert "fallback" not in traj.meta
    # it stalled inside the pocket, in front of the bottom
    end = cup.robot.tip(traj.positions[-1])
    assert 0.2 < end[1] < 0.4 and 2.4 < end[0] < 2.9


def test_fallback_reaches_the_goal_and_says_so(cup, rescued):
    g = rescued.goals[0]
    assert g.status is GoalStatus.REACHED
    assert g.method is GoalMethod.FALLBACK and g.reason == ""
    assert g.distance <= cup.tolerance
    paths = rescued.meta["fallback"]["tip_paths"]
    assert paths and paths[0]["status"] == "found" and paths[0]["waypoints"] > 0
    # the tip went round the cup's rim: out of the pocket beyond one of its sides
    tips = np.array([cup.robot.tip(q) for q in rescued.positions])
    beyond = (tips[:, 0] < 2.38) | (tips[:, 0] > 2.92) | (np.abs(tips[:, 2]) > 0.27)
    assert np.any(beyond & (tips[:, 1] > 0.2))


def test_fallback_trajectory_passes_the_independent_check(cup, rescued):
    assert assert_safe(cup, rescued).ok


def test_cli_flag_gives_the_same_trajectory_bit_for_bit(tmp_path, rescued):
    out = tmp_path / "t.json"
    assert main(["plan", str(CUP), "-o", str(out), "--fallback"]) == 0
    again = Trajectory.from_json(out)
    assert again.positions.tobytes() == rescued.positions.tobytes()
    assert again.goals == rescued.goals
    strip = [
        {k: v for k, v in p.items() if k != "compute_time"}
        for p in again.meta["fallback"]["tip_paths"]
    ]
    assert strip == [
        {k: v for k, v in p.items() if k != "compute_time"}
        for p in rescued.meta["fallback"]["tip_paths"]
    ]


def test_scene_key_turns_it_on_and_bad_values_name_the_field():
    data = {"robot": "float_arm", "goals": [[2.0, 0.0, 0.0]], "fallback": "rrt"}
    assert scene_from_dict(data).fallback == "rrt"
    assert scene_from_dict({**data, "fallback": "none"}).fallback is None
    with pytest.raises(SceneFileError, match="fallback"):
        scene_from_dict({**data, "fallback": "prm"})
    args = build_parser().parse_args(["plan", "s.yaml", "-o", "t.json", "--fallback"])
    assert args.fallback == "rrt"  # a bare --fallback is the tip-path RRT
    for choice in ("bridge", "none"):
        args = build_parser().parse_args(["plan", "s.yaml", "-o", "t.json", "--fallback", choice])
        assert args.fallback == choice
    with pytest.raises(vofabrik.InvalidInputError, match="fallback"):
        vofabrik.plan(scene_from_dict(data), fallback="prm")


def test_goal_records_round_trip_and_old_files_load(tmp_path, rescued):
    path = tmp_path / "t.json"
    rescued.to_json(path)
    data = json.loads(path.read_text())
    assert data["goals"][0]["method"] == "fallback" and data["goals"][0]["reason"] == ""
    assert Trajectory.from_json(path).goals == rescued.goals
    for g in data["goals"]:  # a file written before the fallback existed
        del g["method"], g["reason"]
    path.write_text(json.dumps(data))
    old = Trajectory.from_json(path)
    assert old.goals[0].method is GoalMethod.LOCAL and old.goals[0].reason == ""
    data["goals"][0]["method"] = "teleport"
    path.write_text(json.dumps(data))
    with pytest.raises(vofabrik.TrajectoryFileError, match=r"goals\[0\]"):
        Trajectory.from_json(path)


def _closed_box(center, half, t=0.04) -> tuple[Box, ...]:
    """Six plates enclosing a cube of half side ``half`` around ``center`` [m]."""
    c = np.asarray(center, dtype=float)
    out = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            off = np.zeros(3)
            off[axis] = sign * (half + t / 2)
            size = np.full(3, 2 * half + 2 * t)
            size[axis] = t
            out.append(Box(c + off, size))
    return tuple(out)


def test_no_tip_path_is_a_blocked_status_with_the_reason():
    arm = vofabrik.robots.float_arm()
    goal = [2.2, 0.5, 0.0]
    scene = Scene(arm, np.zeros(19), [goal], _closed_box(goal, 0.15), max_steps=200)
    traj = vofabrik.plan(scene, fallback=RRT(max_nodes=300, max_samples=600))
    g = traj.goals[0]
    assert g.status is GoalStatus.BLOCKED
    assert g.method is GoalMethod.LOCAL  # no tip path was found, so none was followed
    assert g.reason.startswith("fallback: no clear tip path found")
    assert traj.meta["fallback"]["tip_paths"][0]["status"] == "no_path"
    # the same directly, and a goal out of reach
    path = plan_tip_path(scene, traj.positions[-1], goal, rrt=RRT(max_nodes=300, max_samples=600))
    assert path.status is TipPathStatus.NO_PATH and not path.found
    assert path.waypoints.shape == (0, 3) and np.isinf(path.length)
    far = plan_tip_path(scene, scene.start, [9.0, 0.0, 0.0])
    assert far.status is TipPathStatus.NO_PATH and "reach" in far.reason


def test_the_scene_key_is_used_unless_plan_says_otherwise():
    arm = vofabrik.robots.float_arm()
    goal = [2.2, 0.5, 0.0]
    scene = Scene(arm, np.zeros(19), [goal], _closed_box(goal, 0.15), max_steps=200, fallback="rrt")
    on = vofabrik.plan(scene)
    assert on.goals[0].reason.startswith("fallback: ") and "fallback" in on.meta
    assert on.meta["fallback"]["tip_paths"][0]["samples"] > 0
    off = vofabrik.plan(scene, fallback=False)
    assert off.goals[0].reason == "stalled" and "fallback" not in off.meta
    assert off.positions.tobytes() == on.positions.tobytes()  # nothing found, nothing followed


@pytest.fixture(scope="module")
def two_spheres() -> Scene:
    arm = vofabrik.robots.float_arm()
    obstacles = (Sphere([2.62, 0.3, 0.0], 0.1), Sphere([2.4, 0.42, 0.05], 0.08))
    return Scene(arm, np.zeros(19), [[2.3, 0.7, 0.0]], obstacles)


def test_rrt_alone_gives_a_clear_tip_path_checked_by_fcl(two_spheres):
    scene = two_spheres
    robot = scene.robot
    goal = scene.goals[0]
    path = plan_tip_path(scene, scene.start, goal)
    assert path.found and path.reason == ""
    w = path.waypoints
    assert np.array_equal(w[-1], goal)
    tips = np.vstack([robot.tip(scene.start), w])
    steps = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    assert np.all(steps <= RRT().step + 1e-12)
    assert path.length == pytest.approx(float(np.sum(steps)))
    # the tip's sphere swept along every segment stays clear of the spheres by the margin (FCL)
    tip_r = CollisionModel.from_robot(robot).tip_radius
    for a, b in itertools.pairwise(tips):
        for ob in scene.obstacles:
            d = capsule_distance(a, b, tip_r, ob.center, ob.center, ob.radius)
            assert d >= scene.margin
    # every waypoint has the IK's configuration: its tip there, in limits, clear (FCL)
    assert path.configurations.shape == (len(w), robot.n_joints)
    for p, q in zip(w, path.configurations):
        assert np.linalg.norm(robot.tip(q) - p) <= scene.tolerance
        assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
        a, b, r = robot.capsules_world(q)
        for ob in scene.obstacles:
            for i in range(len(r)):
                assert capsule_distance(a[i], b[i], r[i], ob.center, ob.center, ob.radius) >= (
                    scene.margin - 1e-9
                )
        assert self_clearance(robot, q) >= scene.margin - 1e-9


def test_rrt_is_deterministic_and_seeded(two_spheres):
    scene = two_spheres
    a = plan_tip_path(scene, scene.start, scene.goals[0], rrt=RRT(seed=3))
    b = plan_tip_path(scene, scene.start, scene.goals[0], rrt=RRT(seed=3))
    assert a.waypoints.tobytes() == b.waypoints.tobytes()
    assert a.configurations.tobytes() == b.configurations.tobytes()
    assert (a.nodes, a.samples) == (b.nodes, b.samples)


def test_detour_passes_waypoints_and_measures_what_is_left(two_spheres):
    scene = two_spheres
    path = plan_tip_path(scene, scene.start, scene.goals[0])
    d = Detour(path, 0.02)
    w = path.waypoints
    assert np.array_equal(d.target(w[0] + 0.05), w[0])
    assert np.array_equal(d.target(w[0] + 0.01), w[1]) and d.index == 1
    assert d.remaining(w[-1]) >= 0.0
    d.index = len(w) - 1
    assert d.remaining(w[-1]) == 0.0


def test_bad_settings_name_the_field():
    with pytest.raises(vofabrik.InvalidInputError, match="fallback.step"):
        RRT(step=0.0)
    with pytest.raises(vofabrik.InvalidInputError, match="fallback.max_nodes"):
        RRT(max_nodes=0)


def test_rrt_avoids_spheres_given_beyond_the_scene(two_spheres):
    # as the planner passes them when a sensor adds spheres the scene does not have
    scene = two_spheres
    robot = scene.robot
    extra = Sphere([2.35, 0.18, 0.02], 0.06)  # on the path found without it
    tip_r = CollisionModel.from_robot(robot).tip_radius
    before = np.vstack(
        [robot.tip(scene.start), plan_tip_path(scene, scene.start, scene.goals[0]).waypoints]
    )
    assert (
        min(
            capsule_distance(a, b, tip_r, extra.center, extra.center, extra.radius)
            for a, b in itertools.pairwise(before)
        )
        < scene.margin
    )
    s = scene.spheres
    spheres = (np.vstack([s.centers, [extra.center]]), np.append(s.radii, extra.radius))
    path = plan_tip_path(scene, scene.start, scene.goals[0], spheres=spheres)
    assert path.found
    tips = np.vstack([robot.tip(scene.start), path.waypoints])
    for a, b in itertools.pairwise(tips):
        for ob in (*scene.obstacles, extra):
            assert capsule_distance(a, b, tip_r, ob.center, ob.center, ob.radius) >= scene.margin
    for q in path.configurations:
        a, b, r = robot.capsules_world(q)
        d = min(
            capsule_distance(a[i], b[i], r[i], extra.center, extra.center, extra.radius)
            for i in range(len(r))
        )
        assert d >= scene.margin - 1e-9


def _box_points(box: Box, spacing: float = 0.02) -> np.ndarray:
    """Points filling ``box`` (axis-aligned) on a grid about ``spacing`` apart [m], ``(k, 3)``."""
    lo, hi = box.center - box.size / 2, box.center + box.size / 2
    axes = [
        np.linspace(lo[k], hi[k], max(2, int(np.ceil((hi[k] - lo[k]) / spacing)) + 1))
        for k in range(3)
    ]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def test_with_a_sensor_the_tip_path_avoids_the_sensed_obstacles():
    from vofabrik.scene.sensed import Sensor

    arm = vofabrik.robots.float_arm()
    goal = [2.2, 0.5, 0.0]
    # the closed box only as a sensed cloud: the scene itself has no obstacle
    cloud = np.vstack([_box_points(b) for b in _closed_box(goal, 0.15)])
    scene = Scene(arm, np.zeros(19), [goal], max_steps=200)
    sensor = Sensor.from_points(cloud, voxel=0.05)
    traj = vofabrik.plan(scene, sensor=sensor, fallback=RRT(max_nodes=300, max_samples=600))
    g = traj.goals[0]
    assert g.status is GoalStatus.BLOCKED and g.method is GoalMethod.LOCAL
    # among the scene's own obstacles (none) the straight path would do; the sensed box has none
    assert plan_tip_path(scene, traj.positions[-1], goal).found
    assert traj.meta["fallback"]["tip_paths"][0]["status"] == "no_path"
    assert g.reason.startswith("fallback: no clear tip path found")


# ---- an oriented goal behind the cup -----------------------------------------------------------

#: The direction the Float Arm's last link ends in when the position fallback reaches the cup's
#: goal (rounded): an orientation it can take there.
CUP_DIRECTION = [0.757, 0.65, 0.073]


@pytest.fixture(scope="module")
def cup_oriented(cup) -> Scene:
    import yaml

    data = yaml.safe_load(CUP.read_text())
    goal = {"position": list(cup.goals[0]), "direction": CUP_DIRECTION, "angle_tolerance": 0.1}
    return scene_from_dict({**data, "goals": [goal]}, str(CUP), CUP.parent)


def test_an_oriented_goal_behind_the_cup_is_reached_only_with_the_fallback(cup_oriented):
    local = vofabrik.plan(cup_oriented).goals[0]
    assert local.status is GoalStatus.BLOCKED and local.method is GoalMethod.LOCAL
    assert local.reason == "stalled" and local.distance > 0.2
    traj = vofabrik.plan(cup_oriented, fallback=True)
    g = traj.goals[0]
    assert g.status is GoalStatus.REACHED and g.method is GoalMethod.FALLBACK
    assert g.distance <= cup_oriented.tolerance
    assert g.angle_error is not None and g.angle_error <= 0.1
    paths = traj.meta["fallback"]["tip_paths"]
    assert [p["status"] for p in paths] == ["found"] and paths[0]["goal"] == 0
    # the last link's direction by forward kinematics agrees with the record
    pts = cup_oriented.robot.forward_kinematics(traj.positions[-1])
    u = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
    d = np.array(CUP_DIRECTION) / np.linalg.norm(CUP_DIRECTION)
    assert np.arccos(np.clip(u @ d, -1.0, 1.0)) == pytest.approx(g.angle_error, abs=1e-6)
    assert assert_safe(cup_oriented, traj).ok


def test_an_oriented_goal_with_the_bridge_fallback_says_the_bridge_is_for_positions(cup_oriented):
    g = vofabrik.plan(cup_oriented, fallback="bridge").goals[0]
    assert g.status is GoalStatus.BLOCKED and g.method is GoalMethod.LOCAL
    assert g.reason == "stalled (the bridge fallback is for position goals)"

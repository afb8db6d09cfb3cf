"""The bridge fallback (vofabrik.planning.bridge): joint-space connection, retiming, statuses,
options.

The run it exists for, VO-FABRIK steps from the wrapped cavity home, is in
tests/test_experiment.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from fcl_ref import capsule_distance, self_clearance
from scenes import snake8
from vofabrik.planning import bridge
from vofabrik.planning.run import Run
from vofabrik.planning.settings import RESOLUTION
from vofabrik.scene import Box, Scene, SceneFileError, Sphere
from vofabrik.scene.file import scene_from_dict

pytest.importorskip("coal")

SPHERE = Sphere([0.6, 0.3, 0.0], 0.1)


def _scene(obstacles=(SPHERE,), goals=((1.0, 0.2, 0.0),)) -> Scene:
    arm = snake8()
    return Scene(arm, np.zeros(8), np.array(goals), tuple(obstacles), max_steps=100)


def _ends(arm):
    qa = np.zeros(arm.n_joints)
    qb = qa.copy()
    qb[0] = 0.7  # the whole arm swung past the sphere
    return qa, qb


def _fcl_clearance(scene: Scene, q: np.ndarray) -> float:
    a, b, r = scene.robot.capsules_world(q)
    s = scene.spheres
    obs = min(
        capsule_distance(a[i], b[i], r[i], c, c, rs)
        for i in range(len(r))
        for c, rs in zip(s.centers, s.radii)
    )
    return min(obs, self_clearance(scene.robot, q))


def test_connect_goes_round_a_sphere_the_straight_motion_hits():
    scene = _scene()
    run = Run(scene, RESOLUTION)
    qa, qb = _ends(scene.robot)
    assert not run.motion(qa, qb, 0.0, None)[0]  # the straight joint motion collides
    path = bridge.connect(run, qa, qb, 0.0, bridge.BridgeSettings())
    assert path is not None
    assert np.array_equal(path[0], qa) and np.array_equal(path[-1], qb)
    steps = bridge._retime(run, path)
    assert np.array_equal(steps[-1], qb)
    # independently: FCL at 20 points along every step's straight motion
    prev = qa
    for q in steps:
        for u in np.linspace(0.0, 1.0, 20):
            assert _fcl_clearance(scene, prev + u * (q - prev)) >= scene.margin
        prev = q


def test_connect_is_deterministic():
    scene = _scene()
    run = Run(scene, RESOLUTION)
    qa, qb = _ends(scene.robot)
    p1 = bridge.connect(run, qa, qb, 0.0, bridge.BridgeSettings(seed=3))
    p2 = bridge.connect(run, qa, qb, 0.0, bridge.BridgeSettings(seed=3))
    assert p1 is not None and p2 is not None
    assert len(p1) == len(p2) and all(np.array_equal(a, b) for a, b in zip(p1, p2))


def test_retime_keeps_each_joint_within_its_speed_and_the_tip_within_its_step():
    scene = _scene(obstacles=())
    run = Run(scene, RESOLUTION)
    qa = np.zeros(8)
    qb = np.full(8, 0.6)
    steps = bridge._retime(run, [qa, qb])
    prev = qa
    for q in steps:
        assert np.all(np.abs(q - prev) <= run.rate)
        assert np.linalg.norm(run.tip(q) - run.tip(prev)) <= run.tip_step
        prev = q
    assert np.allclose(steps[-1], qb)


def test_bridge_declines_with_moving_obstacles():
    moving = Sphere([0.6, -0.5, 0.0], 0.05, [0.0, 0.01, 0.0])
    scene = _scene(obstacles=(SPHERE, moving))
    run = Run(scene, RESOLUTION)
    res = bridge.plan_bridge(run, np.zeros(8), np.array([1.0, 0.2, 0.0]), 0.0)
    assert res.status is bridge.BridgeStatus.MOVING_OBSTACLES
    assert len(res.path) == 0


def test_bridge_says_when_no_home_leads_to_the_goal():
    # a goal behind a wall wider than the arm's reach round it, beside the straight arm (which
    # is clear, so the planner tries from it, and stalls)
    wall = Box([0.0, 0.6, 0.0], [2.4, 0.04, 2.4])
    goal = (0.3, 0.9, 0.0)
    scene = _scene(obstacles=(wall,), goals=(goal,))
    run = Run(scene, RESOLUTION)
    assert len(bridge._seeds(run)) == 1  # the zero configuration
    res = bridge.plan_bridge(
        run,
        np.zeros(8),
        np.array(goal),
        0.0,
        settings=bridge.BridgeSettings(max_steps=60),
    )
    assert res.status is bridge.BridgeStatus.NO_GOAL_CONFIGURATION
    assert res.reason


def test_relieved_steps_are_less_strained_than_plain_ones():
    scene = _scene(obstacles=())
    q = np.array([0.7, 0.7, 0.7, 0.7, 0.2, 0.0, 0.0, 0.0])  # curled by the base
    goal = np.array([0.9, 0.4, 0.2])
    plain = Run(scene, RESOLUTION).step(q, goal, 0.0)
    relieved_run = Run(scene, RESOLUTION, relieve=True)
    relieved = relieved_run.step(q, goal, 0.0)
    assert plain is not None and relieved is not None
    assert relieved_run.strain(relieved[0]) < relieved_run.strain(plain[0])


def test_scene_file_takes_fallback_bridge_and_names_a_bad_value():
    data = {"robot": "float_arm", "goals": [[2.0, 0.0, 0.0]], "fallback": "bridge"}
    assert scene_from_dict(data).fallback == "bridge"
    with pytest.raises(SceneFileError, match="fallback"):
        scene_from_dict({**data, "fallback": "teleport"})


def test_a_shorter_joint_space_search_is_the_start_of_a_longer_one():
    """The search's generator is seeded, so one with fewer samples stops where one with more
    would go on: the bridge's short first round (``probe``) finds exactly the path the full
    search finds whenever it finds one."""
    scene = _scene()
    run = Run(scene, RESOLUTION)
    qa, qb = _ends(scene.robot)
    settings = bridge.BridgeSettings()
    full = bridge.connect(run, qa, qb, 0.0, settings)
    assert full is not None
    need = next(m for m in range(1, 200) if bridge.connect(run, qa, qb, 0.0, settings, m))
    assert need > 1  # (else the comparison below proves little)
    assert bridge.connect(run, qa, qb, 0.0, settings, need - 1) is None
    short = bridge.connect(run, qa, qb, 0.0, settings, need)
    assert short is not None and len(short) == len(full)
    assert all(np.array_equal(a, b) for a, b in zip(short, full))


@pytest.mark.parametrize(
    ("probe", "rounds"), [(1000, (1000, 10000)), (0, (10000,)), (10000, (10000,))]
)
def test_the_bridge_probes_every_retreat_point_before_the_full_search(probe, rounds, monkeypatch):
    """With ``probe`` samples each retreat point is tried in turn (the backward plan walked
    to it once), then each again with the full budget, in the same order; when none connects
    the status says so."""
    scene = _scene()
    run = Run(scene, RESOLUTION)
    calls = []

    def no_connection(run_, a, b, t, settings, samples=None):
        calls.append((samples, b.copy()))
        return None

    monkeypatch.setattr(bridge, "connect", no_connection)
    retreat = [np.array([0.9, -0.3, 0.0]), np.array([0.7, -0.5, 0.0])]
    settings = bridge.BridgeSettings(probe=probe)
    res = bridge.plan_bridge(run, np.zeros(8), np.array([1.0, 0.2, 0.0]), 0.0, retreat, settings)
    assert res.status is bridge.BridgeStatus.NO_CONNECTION
    assert [s for s, _ in calls] == [s for s in rounds for _ in range(3)]
    ends = [b for _, b in calls[:3]]
    assert all(np.array_equal(b, e) for (_, b), e in zip(calls, ends * len(rounds)))
    # each retreat point's backward plan goes on from the last one's end
    assert not np.array_equal(ends[0], ends[1]) and not np.array_equal(ends[1], ends[2])

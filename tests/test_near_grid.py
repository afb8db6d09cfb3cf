"""The grid-accelerated near-sphere query returns exactly what the brute-force one does."""

from __future__ import annotations

import numpy as np
import pytest

import vofabrik
from vofabrik import near, planner, safety
from vofabrik.scene.builtin import cavity
from vofabrik.scene.obstacles import Sphere
from vofabrik.scene.scene import Scene


def _scenes():
    yield cavity("extended")
    rng = np.random.default_rng(11)
    arm = vofabrik.robots.snake(8)
    spheres = tuple(
        Sphere(
            rng.uniform([-1.5, -1.5, -1.5], [1.5, 1.5, 1.5]),
            float(rng.uniform(0.005, 0.2)),
            rng.normal(0.0, 0.2, 3) if k % 7 == 0 else (0.0, 0.0, 0.0),
        )
        for k in range(400)
    )
    yield Scene(arm, np.zeros(8), [[0.5, 0.5, 0.0]], spheres, margin=0.0, name="cloud")


@pytest.mark.parametrize("scene", list(_scenes()), ids=lambda s: s.name)
def test_grid_query_equals_brute_force(scene):
    run = planner._Run(scene, planner.RESOLUTION)
    arm, c, a = scene.robot, scene.robot.capsules, run.arr
    rng = np.random.default_rng(5)
    for _ in range(100):
        q = rng.uniform(arm.lower, arm.upper)
        t = float(rng.uniform(0.0, 3.0))
        d = float(rng.uniform(0.0, 0.8))
        want = safety.near_spheres(
            arm.origins, arm.axes, c.frame, c.a, c.b, c.radius, q,
            a.centers, a.radii, a.velocities, t, scene.time_step, d,
        )  # fmt: skip
        assert np.array_equal(run.near(q, t, d), want)


def _walk(arm, rng, n, scale):
    """Configurations along a random walk inside the limits, steps of about ``scale`` [rad]."""
    q = 0.5 * (arm.lower + arm.upper)
    for _ in range(n):
        q = np.clip(q + rng.normal(0.0, scale, arm.n_joints), arm.lower, arm.upper)
        yield q


@pytest.mark.parametrize("scale", [0.002, 0.02, 0.2])
def test_step_near_reuses_a_superset_and_equals_a_fresh_query(scale):
    """The cached step query gives the grid query's array at every step, small moves (reused
    superset), large ones (new query) and after the scene's arrays change (a new frame)."""
    scene = cavity("extended")
    run = planner._Run(scene, planner.RESOLUTION)
    rng = np.random.default_rng(17)
    reused = 0
    for k, q in enumerate(_walk(scene.robot, rng, 150, scale)):
        if k == 75:  # as a sensed frame would: new arrays, so the cache must not be used
            run.arr = planner._arrays(scene, (np.array([[2.0, 0.0, 0.0]]), np.array([0.05])))
        before = run._near_cache
        got = run.step_near(q, 0.0)
        want = run.near(q, 0.0, planner.NEAR)
        assert got.dtype == want.dtype and np.array_equal(got, want), k
        reused += run._near_cache is before and before is not None
    if scale == 0.002:
        assert reused > 100  # the superset does get reused
    if scale == 0.2:
        assert reused < 10


def test_filter_superset_refuses_a_stale_superset():
    scene = cavity("extended")
    arm, c = scene.robot, scene.robot.capsules
    run = planner._Run(scene, planner.RESOLUTION)
    q0 = np.zeros(arm.n_joints)
    ref_a, ref_b = near.capsule_segments(arm.origins, arm.axes, c.frame, c.a, c.b, q0)
    sup = run.near(q0, 0.0, planner.NEAR + near.PAD)
    q1 = q0.copy()
    q1[0] = 0.1  # swings the far end of the 2.5 m arm by about 0.25 m
    idx, valid = near.filter_superset(
        arm.origins, arm.axes, c.frame, c.a, c.b, c.radius, q1, run.arr.centers, run.arr.radii,
        planner.NEAR, ref_a, ref_b, sup, near.PAD,
    )  # fmt: skip
    assert not valid and len(idx) == 0

"""The grid-accelerated near-sphere query returns exactly what the brute-force one does."""

from __future__ import annotations

import numpy as np
import pytest

import vofabrik
from vofabrik import planner, safety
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

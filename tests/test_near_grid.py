"""The grid-accelerated near-sphere query returns exactly what the brute-force one does."""

from __future__ import annotations

import numpy as np
import pytest

import vofabrik
from vofabrik.planning import near
from vofabrik.planning.arrays import arrays
from vofabrik.planning.run import Run
from vofabrik.planning.settings import NEAR, RESOLUTION
from vofabrik.safety import configuration as safety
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
    # a long arm by a few spheres: most of its boxes' rows of cells are empty, and the query
    # sweeps (see safety.CELLS_ROW)
    arm = vofabrik.robots.snake(120, link_length=0.05)
    spheres = tuple(Sphere([0.3 * k, 0.12, 0.0], 0.05) for k in range(1, 6))
    yield Scene(arm, np.zeros(120), [[1.0, 1.0, 0.0]], spheres, margin=0.0, name="long")


@pytest.mark.parametrize("scene", list(_scenes()), ids=lambda s: s.name)
def test_grid_query_equals_brute_force(scene):
    run = Run(scene, RESOLUTION)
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


@pytest.mark.parametrize("scene", list(_scenes()), ids=lambda s: s.name)
def test_the_grid_query_s_two_ways_find_the_same_spheres(scene):
    """The grid query visits the capsules' cells or sweeps over every static sphere, whichever
    its cost model rates cheaper (``safety.CELLS_ROW`` ...): each way, on its own, finds exactly
    the static spheres the brute-force query finds, at small and large distances."""
    run = Run(scene, RESOLUTION)
    arm, c, a = scene.robot, scene.robot.capsules, run.arr
    static = np.setdiff1d(np.arange(len(a.radii)), a.moving)
    rng = np.random.default_rng(6)
    for _ in range(60):
        q = rng.uniform(arm.lower, arm.upper)
        d = float(rng.uniform(0.0, 0.8))
        want = safety.near_spheres(
            arm.origins, arm.axes, c.frame, c.a, c.b, c.radius, q,
            a.centers[static], a.radii[static], a.velocities[static], 0.0, 0.0, d,
        )  # fmt: skip
        pa, pb, mids, reach, boxes, dims, _ = safety.query_boxes(
            arm.origins, arm.axes, c.frame, c.a, c.b, c.radius, q, d,
            a.grid_geo, a.grid_start, a.grid_cell, a.static_r_max,
        )  # fmt: skip
        keep = np.empty(len(a.radii), dtype=np.int64)
        n = safety.near_sweep(
            pa, pb, c.radius, mids, reach, boxes, dims, a.centers, a.radii, d,
            a.grid_start, a.grid_items, keep,
        )  # fmt: skip
        assert np.array_equal(np.sort(keep[:n]), static[want])
        n = safety.near_cells(
            pa, pb, c.radius, mids, reach, boxes, dims, a.centers, a.radii, d,
            a.grid_start, a.grid_items, keep,
        )  # fmt: skip
        assert np.array_equal(np.sort(keep[:n]), static[want])


def test_the_grid_query_takes_both_ways_in_these_scenes():
    """``test_grid_query_equals_brute_force`` goes through both of the query's ways: the cost
    model picks the cells in the cavity and the sweep by the long arm."""
    chosen = {}
    for scene in _scenes():
        run = Run(scene, RESOLUTION)
        arm, c, a = scene.robot, scene.robot.capsules, run.arr
        rng = np.random.default_rng(5)
        ways = set()
        for _ in range(100):
            q = rng.uniform(arm.lower, arm.upper)
            d = float(rng.uniform(0.0, 0.8))
            ways.add(bool(safety.query_boxes(
                arm.origins, arm.axes, c.frame, c.a, c.b, c.radius, q, d,
                a.grid_geo, a.grid_start, a.grid_cell, a.static_r_max,
            )[6]))  # fmt: skip
        chosen[scene.name] = ways
    assert False in chosen["cavity-extended"]
    assert True in chosen["long"]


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
    run = Run(scene, RESOLUTION)
    rng = np.random.default_rng(17)
    reused = 0
    for k, q in enumerate(_walk(scene.robot, rng, 150, scale)):
        if k == 75:  # as a sensed frame would: new arrays, so the cache must not be used
            run.arr = arrays(scene, (np.array([[2.0, 0.0, 0.0]]), np.array([0.05])))
        before = run._near_cache
        got = run.step_near(q, 0.0)
        want = run.near(q, 0.0, NEAR)
        assert got.dtype == want.dtype and np.array_equal(got, want), k
        reused += run._near_cache is before and before is not None
    if scale == 0.002:
        assert reused > 100  # the superset does get reused
    if scale == 0.2:
        assert reused < 10


def test_after_a_new_frame_the_near_spheres_are_queried_directly_then_kept_again():
    """Arrays that changed since the kept superset (a sensor's new frame) are queried
    directly, without a new superset; a second step on the same arrays makes one, and later
    steps reuse it; every step's array is the fresh query's (``_Run.direct_near``)."""
    scene = cavity("extended")
    run = Run(scene, RESOLUTION)
    rng = np.random.default_rng(19)
    walk = _walk(scene.robot, rng, 12, 0.002)
    kinds = []
    for k, q in enumerate(walk):
        if k in (3, 4, 8):  # new frames: one each at steps 3 and 4, another at 8
            sensed = (np.array([[2.0, 0.1 * k, 0.0]]), np.array([0.05]))
            run.arr = arrays(scene, sensed)
        before, direct = run._near_cache, run.direct_near()
        got = run.step_near(q, 0.0)
        want = run.near(q, 0.0, NEAR)
        assert np.array_equal(got, want), k
        kept = run._near_cache
        if direct:
            assert kept is before  # no superset made for arrays that may change again
        kinds.append("direct" if direct else ("reused" if kept is before else "made"))
    assert kinds == ["made", "reused", "reused", "direct", "direct", "made", "reused", "reused",
                     "direct", "made", "reused", "reused"]  # fmt: skip


def test_filter_superset_refuses_a_stale_superset():
    scene = cavity("extended")
    arm, c = scene.robot, scene.robot.capsules
    run = Run(scene, RESOLUTION)
    q0 = np.zeros(arm.n_joints)
    ref_a, ref_b = near.capsule_segments(arm.origins, arm.axes, c.frame, c.a, c.b, q0)
    sup = run.near(q0, 0.0, NEAR + near.PAD)
    q1 = q0.copy()
    q1[0] = 0.1  # swings the far end of the 2.5 m arm by about 0.25 m
    idx, valid = near.filter_superset(
        arm.origins, arm.axes, c.frame, c.a, c.b, c.radius, q1, run.arr.centers, run.arr.radii,
        NEAR, ref_a, ref_b, sup, near.PAD,
    )  # fmt: skip
    assert not valid and len(idx) == 0


@pytest.mark.parametrize("cell", [0.1, 0.15, 1 / 3])
def test_each_sphere_s_cell_holds_its_centre_to_within_rounding(cell):
    # the grid keys by multiplying with 1 / cell: next to a cell face a centre may fall in the
    # neighbouring cell, but only by rounding, far inside the queries' 1e-9 m slack
    from vofabrik.geometry import grid

    rng = np.random.default_rng(2)
    lattice = (rng.integers(-40, 40, (3000, 3)) * cell).astype(np.float64)
    lattice[:5] = 0.0  # the corner itself
    jitter = lattice + rng.integers(-2, 3, lattice.shape) * np.spacing(lattice)
    close = lattice + rng.uniform(-1e-9, 1e-9, lattice.shape)  # off the faces by more than that
    spread = rng.uniform(-4.0, 4.0, (1000, 3))
    for centres in (lattice, jitter, close, spread, np.concatenate([lattice, spread])):
        geo, start, items, used = grid.build(centres, cell)
        dims = geo[3:].astype(np.int64)
        cells = np.repeat(np.arange(len(start) - 1), np.diff(start))
        idx = np.stack(np.unravel_index(cells, tuple(dims)), axis=1)
        low = geo[:3] + idx * used
        inside = (centres[items] >= low - 1e-12) & (centres[items] <= low + used + 1e-12)
        edge = (idx == dims - 1) & (centres[items] >= low)  # the last cell takes the far face
        assert np.all(inside | edge)
        assert np.array_equal(np.sort(items), np.arange(len(centres)))

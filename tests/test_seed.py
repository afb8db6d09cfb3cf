"""The straight-chain test, the bent seed and the warm start (vofabrik.ik.seed,
Run.warm_start): definitions, ranges, closed forms, reruns."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import vofabrik
from vofabrik import robots
from vofabrik.ik import seed
from vofabrik.planning import run as planning_run
from vofabrik.planning.run import Run
from vofabrik.planning.settings import NEAR, RESOLUTION, WARM_RATIO
from vofabrik.safety.configuration import gather_spheres


def _line_points(n: int, rng: np.random.Generator) -> np.ndarray:
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    s = np.cumsum(rng.uniform(0.05, 0.2, size=n + 1))
    return rng.normal(size=3) + s[:, None] * u


def _reference(points: np.ndarray) -> bool:
    """The definition, in plain numpy: every node within 1e-6 of the length off the line."""
    base, tip = points[0], points[-1]
    length = np.linalg.norm(tip - base)
    if length < 1e-9:
        return False
    u = (tip - base) / length
    rel = points - base
    off = rel - np.outer(rel @ u, u)
    return bool(np.max(np.linalg.norm(off, axis=1)) <= 1e-6 * length)


def test_straight_line_agrees_with_its_definition() -> None:
    rng = np.random.default_rng(7)
    for k in range(300):
        p = _line_points(int(rng.integers(2, 30)), rng)
        length = np.linalg.norm(p[-1] - p[0])
        if k % 3:  # push one node off the line, by 0.1x to 10x the tolerance
            j = int(rng.integers(1, len(p) - 1))
            d = rng.normal(size=3)
            p[j] += d / np.linalg.norm(d) * length * 1e-6 * 10 ** rng.uniform(-1, 1)
        got = seed.straight_line(p)
        assert (got is not None) == _reference(p), k
        if got is not None:
            base, u, n = got
            np.testing.assert_allclose(base, p[0])
            np.testing.assert_allclose(u * n, p[-1] - p[0], atol=1e-12)


def test_straight_line_of_a_point_is_none() -> None:
    assert seed.straight_line(np.zeros((5, 3))) is None


def test_the_straight_float_arm_is_a_line_and_a_bent_one_is_not() -> None:
    r = robots.float_arm()
    q = np.zeros(r.n_joints)
    assert seed.straight_line(r.forward_kinematics(q)) is not None
    q[3] = 0.01
    assert seed.straight_line(r.forward_kinematics(q)) is None


def test_gather_spheres_is_fancy_indexing() -> None:
    rng = np.random.default_rng(3)
    c, r, v = rng.normal(size=(50, 3)), rng.uniform(size=50), rng.normal(size=(50, 3))
    idx = np.sort(rng.choice(50, size=17, replace=False)).astype(np.int64)
    gc, gr, gv = gather_spheres(idx, c, r, v)
    assert np.array_equal(gc, c[idx]) and np.array_equal(gr, r[idx]) and np.array_equal(gv, v[idx])
    e = gather_spheres(np.zeros(0, dtype=np.int64), c, r, v)
    assert [x.shape for x in e] == [(0, 3), (0,), (0, 3)]


@pytest.fixture(scope="module")
def arm():
    return vofabrik.robots.float_arm()


def _line(robot, q):
    line = seed.straight_line(robot.forward_kinematics(q))
    assert line is not None
    return line


def test_extrapolated_repeats_the_motion_inside_the_range():
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(-1, 1, 7)
        q_prev = q + rng.normal(scale=0.3, size=7)
        lo, hi = q - rng.uniform(0, 0.3, 7), q + rng.uniform(0, 0.3, 7)
        g = seed.extrapolated(q_prev, q, lo, hi)
        assert np.all(g >= lo) and np.all(g <= hi)
        inside = (2 * q - q_prev >= lo) & (2 * q - q_prev <= hi)
        assert np.allclose(g[inside], (2 * q - q_prev)[inside], atol=1e-15)
        assert np.all((g[~inside] == lo[~inside]) | (g[~inside] == hi[~inside]))


@pytest.mark.parametrize("s", [0.001, 0.005, 0.02, 0.04])
def test_sized_hump_shortens_the_straight_chain_by_its_closed_form(arm, s):
    q = np.zeros(arm.n_joints)
    line = _line(arm, q)
    base, u, _ = line
    seed_q = seed.straight_seed(arm, q, arm.lower, arm.upper, s)
    moved = np.flatnonzero(seed_q != q)
    assert len(moved) == 3
    tip = arm.forward_kinematics(seed_q)[-1]
    # the Float Arm's parallel joints are evenly spaced: the tip stays on the line, s closer
    assert abs(seed.shortening(line, tip) - s) < 1e-9
    assert np.linalg.norm((tip - base) - ((tip - base) @ u) * u) < 1e-9
    pts = arm.forward_kinematics(q)
    span = float((pts[moved[2]] - pts[moved[0]]) @ u)
    eps = seed.hump_angle(s, span)
    assert np.allclose(np.abs(seed_q[moved]), [eps, 2 * eps, eps], atol=1e-12)


def test_sized_hump_is_capped_by_the_step_range(arm):
    q = np.zeros(arm.n_joints)
    rate = 0.2
    lo, hi = np.maximum(arm.lower, q - rate), np.minimum(arm.upper, q + rate)
    want = seed.hump_angle(0.02, 0.6)  # 0.26 rad: its middle turn, 0.52 rad, is out of range
    assert 2 * want > rate
    g = seed.straight_seed(arm, q, lo, hi, 0.02)
    assert np.all(g >= lo) and np.all(g <= hi)
    moved = np.flatnonzero(g != q)
    assert np.isclose(np.max(np.abs(g[moved])), rate)  # the middle joint at its bound
    line = _line(arm, q)
    got = seed.shortening(line, arm.forward_kinematics(g)[-1])
    assert 0.0 < got < 0.02
    assert np.isclose(got, 0.6 * (1 - np.cos(rate / 2)), rtol=1e-9)


def test_unsized_hump_is_the_fixed_epsilon(arm):
    q = np.zeros(arm.n_joints)
    g = seed.straight_seed(arm, q, arm.lower, arm.upper)
    assert np.allclose(np.sort(np.abs(g[g != 0])), [seed.EPSILON, seed.EPSILON, 2 * seed.EPSILON])


@pytest.mark.parametrize("eps", [0.02, 0.1, 0.3])
def test_scaled_bend_meets_the_target_shortening_to_small_angle_accuracy(arm, eps):
    q_line = np.zeros(arm.n_joints)
    line = _line(arm, q_line)
    base, u, length = line
    q = seed.straight_seed(arm, q_line, arm.lower, arm.upper, 0.6 * (1 - np.cos(eps)))
    tip = arm.forward_kinematics(q)[-1]
    s_now = seed.shortening(line, tip)
    target = base + (length - 2.0 * s_now) * u  # twice the shortening: λ = √2
    wide = np.full(arm.n_joints, 10.0)
    g = seed.scaled_bend(q_line, base, u, length, q, tip, target, -wide, wide)
    assert len(g) == arm.n_joints
    assert np.allclose(g, np.sqrt(2.0) * q)
    got = seed.shortening(line, arm.forward_kinematics(g)[-1])
    # a pure hump scaled by λ: span (1 - cos λε) against λ² span (1 - cos ε), a relative error
    # of about (λ² - 1) ε² / 12
    assert np.isclose(got, 0.6 * (1 - np.cos(np.sqrt(2.0) * eps)), rtol=1e-9)
    assert abs(got / (2.0 * s_now) - 1.0) <= 1.05 * eps**2 / 12
    # nothing to scale from a straight chain, or towards a target beyond the line's end
    assert (
        len(
            seed.scaled_bend(
                q_line, base, u, length, q_line, base + length * u, target, -wide, wide
            )
        )
        == 0
    )
    assert (
        len(
            seed.scaled_bend(q_line, base, u, length, q, tip, base + 1.01 * length * u, -wide, wide)
        )
        == 0
    )


def test_tip_distance_is_the_forward_kinematics_distance(arm):
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(arm.lower, arm.upper)
        t = rng.normal(size=3)
        d = seed.tip_distance(arm.origins, arm.axes, q, t, np.empty((len(q) + 2, 4, 4)))
        assert np.isclose(d, np.linalg.norm(arm.forward_kinematics(q)[-1] - t), atol=1e-12)


def _setup(run, q, t=0.0):
    return run.setup(q, t, run.near(q, t, NEAR))


def test_warm_start_stays_in_the_step_range_or_is_the_start():
    """Whatever the last motion, the warm start is inside the step's range; it differs from the
    start only for the scaled bend, when it
    lands within WARM_RATIO of the start's distance."""
    scene = vofabrik.load_scene("cavity-extended")
    run = Run(scene, RESOLUTION)
    q0 = np.array(scene.start, dtype=float)
    out = run.step(q0, scene.goals[0], 0.0)
    assert out is not None
    q1 = out[0]
    st = _setup(run, q1, scene.time_step)
    tip = st.points[-1]
    ratio = WARM_RATIO
    rng = np.random.default_rng(0)
    taken = kept = 0
    for k in range(100):
        # the next configuration somewhere in the step's range (and beyond it, clipped)
        q_next = q1 + rng.uniform(-1.5, 1.5) * (st.hi - st.lo) * rng.uniform(0, 1, len(q1))
        q_prev = 2 * q1 - q_next
        if k % 2:  # near the prediction's tip
            target = run.robot.forward_kinematics(np.clip(q_next, st.lo, st.hi))[-1]
            target = target + rng.normal(scale=0.002, size=3)
        else:  # a step of 2 cm anywhere
            d = rng.normal(size=3)
            target = tip + 0.02 * d / np.linalg.norm(d)
        g = run.warm_start(st, q_prev, target)
        assert np.all(g >= st.lo) and np.all(g <= st.hi)
        F = np.empty((len(g) + 2, 4, 4))
        d = seed.tip_distance(run.robot.origins, run.robot.axes, g, target, F)
        if np.array_equal(g, q1):
            kept += 1
        else:  # taken only when it lands within WARM_RATIO of the start's distance
            taken += 1
            assert d < ratio * np.linalg.norm(tip - target)
            ex = seed.extrapolated(q_prev, q1, st.lo, st.hi)
            assert np.allclose(ex, np.clip(q_next, st.lo, st.hi), atol=1e-12)
            q_line, (base, u, length) = run._line  # the chain was straight at q0
            bend = seed.scaled_bend(q_line, base, u, length, q1, tip, target, st.lo, st.hi)
            assert np.array_equal(g, bend)
    assert kept > 10, kept


def test_warm_start_depends_only_on_the_run_so_far():
    """A step from a configuration the run did not just reach starts cold: the same result as a
    fresh run's; a step from where it did is the same on every rerun."""
    scene = vofabrik.load_scene("cavity-extended")
    goal = scene.goals[0]
    q0 = np.array(scene.start, dtype=float)
    fresh = Run(scene, RESOLUTION).step(q0, goal, 0.0)
    run = Run(scene, RESOLUTION)
    q1 = run.step(q0, goal, 0.0)[0]
    q2 = run.step(q1, goal, scene.time_step)[0]
    again = run.step(q0, goal, 0.0)  # not where the last step ended
    assert again[0].tobytes() == fresh[0].tobytes() and again[2] == fresh[2]
    other = Run(scene, RESOLUTION)
    r1 = other.step(q0, goal, 0.0)[0]
    r2 = other.step(r1, goal, scene.time_step)[0]
    assert r2.tobytes() == q2.tobytes()


def test_warm_start_cuts_the_retractions_iterations(monkeypatch):
    """The cavity's retraction along the arm's axis (the first goal): fewer IK iterations, with
    every step still inside the rate bound and the goal reached (work counts, not time)."""
    scene = vofabrik.load_scene("cavity-extended")
    one = dataclasses.replace(scene, goals=scene.goals[:1], name="retraction")
    warm = vofabrik.plan(one, solver="vo-fabrik")
    monkeypatch.setattr(planning_run, "WARM_RATIO", 0.0)
    cold = vofabrik.plan(one, solver="vo-fabrik")
    for traj in (warm, cold):
        assert traj.goals[0].status is vofabrik.GoalStatus.REACHED
        step = np.abs(np.diff(traj.positions, axis=0))
        assert np.all(step <= scene.robot.velocity * scene.time_step)
    its_warm = [s.iterations for s in warm.steps]
    its_cold = [s.iterations for s in cold.steps]
    assert sum(its_warm) < 0.75 * sum(its_cold), (its_warm, its_cold)
    # after the first step the scaled bend starts the retracting chain within the tolerance
    assert its_warm[1:9].count(1) >= 5, its_warm


def test_default_warm_start_leaves_a_scene_without_a_straight_retraction_unchanged(monkeypatch):
    """Only the scaled bend is on by default: where the chain never retracts along its own line
    (the moving sphere: the first target is off the arm's line), the trajectory is the same bit
    for bit as with no warm start."""
    from scenes import moving_sphere

    scene = moving_sphere()
    default = vofabrik.plan(scene)
    monkeypatch.setattr(planning_run, "WARM_RATIO", 0.0)
    cold = vofabrik.plan(scene)
    assert default.positions.tobytes() == cold.positions.tobytes()
    assert [s.iterations for s in default.steps] == [s.iterations for s in cold.steps]

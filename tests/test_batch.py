"""The batch IK API: same answers as one-by-one ``solve_ik``, whatever the thread count."""

from __future__ import annotations

import numba
import numpy as np
import pytest

import vofabrik
from vofabrik.ik.batch import CONVERGED, UNREACHABLE, BatchResult, solve_ik_batch


@pytest.fixture(scope="module")
def targets() -> np.ndarray:
    arm = vofabrik.robots.float_arm()
    rng = np.random.default_rng(20261213)
    qs = rng.uniform(arm.lower, arm.upper, size=(40, arm.n_joints))
    reachable = arm.forward_kinematics(qs)[:, -1]
    # one beyond reach, one at the base: every status and every restart path
    return np.vstack([reachable, [[4.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])


def _same(a: BatchResult, b: BatchResult) -> None:
    for name in ("q", "status", "iterations", "residual", "spheres"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.clearance, b.clearance, equal_nan=True)


@pytest.mark.parametrize("start", ["wrapped", "extended"])
def test_equals_solve_ik_one_by_one(arm, targets, start) -> None:
    q0 = arm.home(start)
    batch = solve_ik_batch(arm, targets, q0)
    assert batch.q.shape == (len(targets), arm.n_joints) and len(batch) == len(targets)
    for i, t in enumerate(targets):
        one = vofabrik.solve_ik(arm, t, q0)
        assert np.array_equal(one.q, batch.q[i])
        assert one.iterations == batch.iterations[i]
        assert one.residual == batch.residual[i]
        assert one.status is batch.statuses()[i]
    assert batch.status[-2] == UNREACHABLE
    assert np.mean(batch.converged) > 0.8
    assert np.all(np.isnan(batch.clearance)) and not batch.q.flags.writeable


def test_per_query_starts_and_options(arm, targets) -> None:
    rng = np.random.default_rng(7)
    starts = rng.uniform(arm.lower, arm.upper, size=(len(targets), arm.n_joints))
    batch = solve_ik_batch(arm, targets, starts, tol=1e-3, max_iter=40, restarts=False)
    for i in range(0, len(targets), 5):
        one = vofabrik.solve_ik(arm, targets[i], starts[i], tol=1e-3, max_iter=40, restarts=False)
        assert np.array_equal(one.q, batch.q[i]) and one.iterations == batch.iterations[i]
    default = solve_ik_batch(arm, targets[:3])
    one = vofabrik.solve_ik(arm, targets[0])
    assert np.array_equal(default.q[0], one.q)


def test_thread_count_does_not_change_the_result(arm, targets) -> None:
    before = numba.get_num_threads()
    one = solve_ik_batch(arm, targets, arm.home("wrapped"), threads=1)
    assert numba.get_num_threads() == before
    many = solve_ik_batch(arm, targets, arm.home("wrapped"), threads=numba.config.NUMBA_NUM_THREADS)
    _same(one, many)
    numba.set_num_threads(1)
    try:
        again = solve_ik_batch(arm, targets, arm.home("wrapped"))
    finally:
        numba.set_num_threads(before)
    _same(one, again)


@pytest.fixture(scope="module")
def cavity() -> vofabrik.Scene:
    return vofabrik.load_scene("cavity-extended")


@pytest.fixture(scope="module")
def cavity_targets() -> np.ndarray:
    # inside the cavity behind the wall: near the arm's line and off it, and one in the wall
    return np.array(
        [[2.6, 0.0, 0.1], [2.5, 0.2, 0.0], [2.3, 0.0, 0.0], [2.8, -0.2, 0.2], [1.42, 0.4, 0.0]]
    )


def test_scene_queries_are_clear_and_deterministic(cavity, cavity_targets) -> None:
    arm = cavity.robot
    kw = {"max_iter": 200}
    one = solve_ik_batch(arm, cavity_targets, cavity.start, cavity, threads=1, **kw)
    two = solve_ik_batch(arm, cavity_targets, cavity.start, cavity, threads=2, **kw)
    _same(one, two)
    assert np.all(one.clearance >= cavity.margin)
    assert np.all((one.q >= arm.lower) & (one.q <= arm.upper))
    assert one.status[0] == CONVERGED  # straight ahead, just short of the tip
    assert one.status[-1] != CONVERGED  # in the wall
    assert np.all(one.spheres > 0) and np.all(one.spheres < len(cavity.spheres.radii))
    tips = arm.forward_kinematics(np.array(one.q))[:, -1]
    assert np.allclose(np.linalg.norm(tips - cavity_targets, axis=1), one.residual)
    # the independent check (FCL on the real shapes) agrees, where it is installed
    pytest.importorskip("coal")
    pytest.importorskip("pinocchio")
    from vofabrik.safety.fcl import ViolationKind, check

    collide = {ViolationKind.COLLISION, ViolationKind.SELF_COLLISION}
    for q in one.q[one.converged]:
        # a one-point trajectory from q (the check of the start point itself is not wanted)
        traj = vofabrik.Trajectory(arm.joint_names, np.array([q]), np.array([0.0]))
        report = check(cavity, traj)
        assert not [v for v in report.violations if v.kind in collide], report.summary()


def test_bad_input(arm, cavity) -> None:
    with pytest.raises(vofabrik.InvalidInputError, match="targets"):
        solve_ik_batch(arm, [[1.0, 2.0]])
    with pytest.raises(vofabrik.InvalidInputError, match=r"targets\[1\]"):
        solve_ik_batch(arm, [[1.0, 0.0, 0.0], [np.nan, 0.0, 0.0]])
    with pytest.raises(vofabrik.InvalidInputError, match="q0"):
        solve_ik_batch(arm, [[1.0, 0.0, 0.0]], np.zeros((2, arm.n_joints)))
    with pytest.raises(vofabrik.JointLimitError):
        solve_ik_batch(arm, [[1.0, 0.0, 0.0]] * 2, np.full((2, arm.n_joints), 3.0))
    with pytest.raises(vofabrik.InvalidInputError, match="threads"):
        solve_ik_batch(arm, [[1.0, 0.0, 0.0]], threads=0)
    blocked = vofabrik.Scene(
        robot=arm,
        start=arm.home("extended"),
        goals=[[2.0, 0.0, 0.0]],
        obstacles=(vofabrik.Sphere([1.0, 0.0, 0.0], 0.05),),
    )
    with pytest.raises(vofabrik.InvalidInputError, match="collision"):
        solve_ik_batch(arm, [[2.0, 0.0, 0.0]], arm.home("extended"), blocked)
    empty = solve_ik_batch(arm, np.zeros((0, 3)))
    assert empty.q.shape == (0, arm.n_joints)

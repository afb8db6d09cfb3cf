"""The paper's experiment, planned and checked by FCL."""

from __future__ import annotations

import pytest

import vofabrik
from vofabrik.scene.builtin import cavity

pytest.importorskip("coal")
pytest.importorskip("pinocchio")


def test_extended_run_reaches_every_goal_with_no_violation():
    scene = cavity("extended")
    traj = vofabrik.plan(scene)
    assert [g.status.value for g in traj.goals] == ["reached"] * 4
    report = vofabrik.check(scene, traj)
    assert report.ok, report.summary()
    assert report.samples > len(traj.positions)  # sub-steps were checked


@pytest.mark.xfail(
    strict=True,
    reason="known: from the wrapped coil the planner stalls on the "
    "first goal (FABRIK cannot uncoil the base part; see issue 3 note)",
)
def test_wrapped_run_reaches_every_goal():
    scene = cavity("wrapped")
    traj = vofabrik.plan(scene)
    assert all(g.status.value == "reached" for g in traj.goals)


def test_wrapped_run_is_safe_even_when_blocked():
    scene = cavity("wrapped")
    traj = vofabrik.plan(scene)
    report = vofabrik.check(scene, traj)
    assert not [v for v in report.violations if v.kind.value != "goal"], report.summary()

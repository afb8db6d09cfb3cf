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
    reason="known: from the wrapped coil the planner reaches the point in front of the "
    "opening, then stalls (the slack ends in a curl by the base with its joints at their "
    "limits; see docs/algorithm.md, Known limits)",
)
def test_wrapped_run_reaches_every_goal():
    scene = cavity("wrapped")
    traj = vofabrik.plan(scene)
    assert all(g.status.value == "reached" for g in traj.goals)


def test_wrapped_run_is_safe_even_when_blocked():
    scene = cavity("wrapped")
    traj = vofabrik.plan(scene)
    assert traj.goals[0].status.value == "reached"  # in front of the opening (the relaxed seeds)
    report = vofabrik.check(scene, traj)
    assert not [v for v in report.violations if v.kind.value != "goal"], report.summary()

"""The paper's experiment, planned and checked by FCL."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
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


def test_wrapped_run_reaches_every_goal_with_the_default_planner_and_no_violation():
    scene = cavity("wrapped")
    assert scene.fallback is None
    traj = vofabrik.plan(scene)
    assert [g.status.value for g in traj.goals] == ["reached"] * 5
    # local steps all the way: no bridge, no home threaded through the opening beforehand
    assert not any(s.status.value == "bridged" for s in traj.steps)
    assert any(s.solver == "diffik" for s in traj.steps)
    report = vofabrik.check(scene, traj)
    assert report.ok, report.summary()
    # planned again: the same trajectory, bit for bit
    again = vofabrik.plan(scene)
    assert np.array_equal(again.positions, traj.positions)
    assert np.array_equal(again.times, traj.times)


def test_wrapped_run_with_vo_fabrik_alone_stalls_safely_in_front_of_the_opening():
    scene = cavity("wrapped")
    traj = vofabrik.plan(scene, fallback="none", solver="vo-fabrik")
    assert traj.goals[0].status.value == "reached"  # in front of the opening (the relaxed seeds)
    assert traj.goals[1].status.value == "blocked"  # the curl by the base: see docs/fallback.md
    report = vofabrik.check(scene, traj)
    assert not [v for v in report.violations if v.kind.value != "goal"], report.summary()


def test_the_bridge_still_takes_vo_fabrik_steps_through_the_opening():
    scene = cavity("wrapped")
    traj = vofabrik.plan(scene, fallback="bridge", solver="vo-fabrik")
    assert [g.status.value for g in traj.goals] == ["reached"] * 5
    # the point in front of the opening by VO-FABRIK steps, the way in by the bridge
    assert [g.method.value for g in traj.goals[:2]] == ["local", "bridge"]
    assert any(s.status.value == "bridged" for s in traj.steps)
    report = vofabrik.check(scene, traj)
    assert report.ok, report.summary()


def test_each_home_is_reported_before_its_comparison_run(monkeypatch):
    """``on_run`` gets a home's default run (``alone`` None) before VO-FABRIK's comparison
    plan starts, so the command can show the first table while the rest runs."""
    from vofabrik import experiment

    events: list[tuple[str, str]] = []
    real_plan = experiment.plan

    def plan(scene, **kwargs):
        events.append(("plan", kwargs.get("solver", "auto")))
        return real_plan(scene, **kwargs)

    def on_run(run):
        assert run.alone is None
        events.append(("reported", run.home))

    monkeypatch.setattr(experiment, "plan", plan)
    runs = experiment.run(independent_check=False, on_run=on_run)
    assert events == [
        ("plan", "auto"),
        ("reported", "wrapped"),
        ("plan", "vo-fabrik"),
        ("plan", "auto"),
        ("reported", "extended"),
        ("plan", "vo-fabrik"),
    ]
    assert [r.home for r in runs] == ["wrapped", "extended"]
    assert all(r.alone is not None for r in runs)
    assert "VO-FABRIK steps alone" not in experiment.table([replace(runs[0], alone=None)])

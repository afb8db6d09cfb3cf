"""The family benchmark's smoke run, and the FCL check on family trajectories.

``benchmarks/family.py --smoke`` runs 3 family scenes (12 steps a goal) for vofabrik and every
peer that is installed; the table comes out and every trajectory went through the independent
check. No timing assertions.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

import pytest

pytest.importorskip("coal")
pytest.importorskip("pinocchio")

import vofabrik
from vofabrik.safety.fcl import ViolationKind
from vofabrik.trajectory import GoalStatus

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCH))

import family  # noqa: E402


@pytest.fixture(scope="module")
def smoke(tmp_path_factory) -> tuple[dict, str]:
    out = tmp_path_factory.mktemp("family") / "family.json"
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        assert family.main(["--smoke", "--json", str(out)]) == 0
    return json.loads(out.read_text(encoding="utf-8")), text.getvalue()


def test_table_is_produced(smoke) -> None:
    data, printed = smoke
    assert data["meta"]["scenes"] == list(family.SMOKE_SCENES)
    for heading in ("#### Totals", "#### By scene", "#### Steps and times"):
        assert heading in printed
    for name in family.SMOKE_SCENES:
        assert f"| {name} | vofabrik |" in printed
    assert "**vofabrik**" in printed
    assert "vofabrik/all" in data["totals"]
    assert data["meta"]["versions"]["vofabrik"]


def test_every_trajectory_was_checked(smoke) -> None:
    data, _ = smoke
    ran = [r for r in data["rows"] if r["ran"]]
    assert {r["scene"] for r in ran} == set(family.SMOKE_SCENES)
    for r in ran:
        assert r["check_samples"] > r["steps"] >= 1  # every point and sub-steps between them
        assert r["check_queries"] > 0
        assert r["goals"] in (3, 5)
        assert 0 <= r["reached"] <= r["goals"]
    for r in (r for r in ran if r["solver"] == "vofabrik"):
        assert r["violations"] == 0, r["first_violation"]  # vofabrik's safety guarantee
        assert r["claimed"] <= r["reached"]  # every goal it claims, the check confirms


@pytest.mark.parametrize("solver", ["mink", "placo"])
def test_peer_rows(smoke, solver) -> None:
    data, _ = smoke
    rows = [r for r in data["rows"] if r["solver"] == solver]
    assert len(rows) == len(family.SMOKE_SCENES)
    if not rows[0]["ran"]:
        why = family.PEERS[solver].available()
        if why is None:
            pytest.fail(f"{solver} is installed but broke: {rows[0]['why_not']}")
        if os.environ.get("VOFABRIK_REQUIRE_PEERS") == "1":
            pytest.fail(f"{solver} should be installed here: {why}")
        pytest.skip(f"{solver}: {why}")
    assert all(r["steps"] == family.SMOKE_STEPS for r in rows)


@pytest.mark.parametrize(
    ("name", "steps"), [("fam_106_coil_n16", 40), ("fam_117_straight_n19", 60)]
)
def test_fcl_check_on_family_trajectories(name, steps) -> None:
    """Whatever the planner reaches, the independent check finds no violation."""
    scene = vofabrik.load_scene(family.FAMILY / f"{name}.yaml")
    scene = replace(scene, max_steps=steps)
    traj = vofabrik.plan(scene)
    report = vofabrik.check(scene, traj)
    bad = [v for v in report.violations if v.kind is not ViolationKind.GOAL]
    assert bad == []
    assert min(report.min_obstacle_clearance, report.min_self_clearance) >= scene.margin
    claimed = [g.status is GoalStatus.REACHED for g in traj.goals]
    assert all(r for c, r in zip(claimed, report.goals_reached) if c)
    assert report.samples > len(traj.positions)

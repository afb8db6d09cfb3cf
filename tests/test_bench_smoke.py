"""The peers benchmark's smoke run (``benchmarks/peers_bench.py --smoke``): it runs and judges.

A few reference steps of the sphere-on-path scene for vofabrik and every peer that is installed
(the others are skipped, naming why). No timing assertions.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("coal")
pytest.importorskip("pinocchio")

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCH))

import peers_bench  # noqa: E402


@pytest.fixture(scope="module")
def smoke(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("peers") / "peers.json"
    assert peers_bench.main(["--smoke", "--json", str(out)]) == 0
    return json.loads(out.read_text(encoding="utf-8"))


def _row(smoke: dict, solver: str) -> dict:
    rows = [r for r in smoke["rows"] if r["solver"] == solver]
    assert len(rows) == 1
    return rows[0]


def test_vofabrik_row(smoke: dict) -> None:
    row = _row(smoke, "vofabrik")
    assert row["ran"] and row["steps"] >= 1
    assert row["fail_kind"] in ("", "goal")  # a few steps do not reach the goal, but stay clear
    assert row["min_clearance"] >= 0.01
    assert smoke["meta"]["versions"]["vofabrik"]


@pytest.mark.parametrize("module", peers_bench.PEER_MODULES)
def test_peer_smoke(smoke: dict, module: str) -> None:
    cls = peers_bench.peer_classes([module])[0]
    row = _row(smoke, cls.name)
    if not row["ran"]:
        why = cls.available()
        if why is not None:
            if os.environ.get("VOFABRIK_REQUIRE_PEERS") == "1":  # CI installed every peer
                pytest.fail(f"{cls.name} should be installed here: {why}")
            pytest.skip(f"{cls.name}: {why}")
        pytest.fail(f"{cls.name} is installed but broke: {row['why_not']}")
    assert row["steps"] >= 1
    assert np.isfinite(row["median_ms"])
    assert row["goals"].endswith("/1")
    # the check ran: its clearances are numbers (None: nothing came within its broad phase)
    assert row["min_clearance_points"] is None or row["min_clearance_points"] > -1.0


def test_reference_path_is_shared() -> None:
    from peers.common import problem_for, reference_path

    scene = peers_bench.load_scene("sphere-on-path")
    path = reference_path(scene)
    step = scene.max_speed * scene.time_step
    tip = scene.robot.forward_kinematics(np.asarray(scene.start))[-1]
    gaps = np.linalg.norm(np.diff(np.vstack([tip, path]), axis=0), axis=1)
    assert np.all(gaps <= step + 1e-12)
    assert np.allclose(path[-1], scene.goals[-1])
    p = problem_for(scene)
    again = type(p).from_json(p.to_json())
    assert np.array_equal(again.path, p.path) and np.array_equal(again.velocity, p.velocity)

"""Smoke runs of the speed and scaling benchmarks (``--smoke``): they run and report, no timing
assertions, and leave the docs alone."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCH))

import bench_common  # noqa: E402
import run_all  # noqa: E402
import scaling  # noqa: E402
import speed  # noqa: E402


def test_speed_smoke(tmp_path) -> None:
    doc = bench_common.DOC.read_text(encoding="utf-8") if bench_common.DOC.exists() else None
    out = tmp_path / "speed.json"
    assert speed.main(["--smoke", "--json", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    assert [p["scene"] for p in data["plans"]] == list(speed.SCENES)
    for p in data["plans"]:
        assert p["step_ms"]["n"] >= 1 and np.isfinite(p["step_ms"]["median"])
    assert data["cold"]["median_s"]["process"] > 0
    rows = data["batch"]["rows"]
    assert {r["threads"] for r in rows} >= {1}
    assert all(r["identical_to_1_thread"] for r in rows)
    assert all(r["qps"] > 0 for r in rows)
    assert data["meta"]["cpu"] and data["meta"]["versions"]["numba"]
    now = bench_common.DOC.read_text(encoding="utf-8") if bench_common.DOC.exists() else None
    assert now == doc  # a smoke run never rewrites the doc


def test_scaling_smoke(tmp_path) -> None:
    out = tmp_path / "scaling.json"
    assert scaling.main(["--smoke", "--json", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    assert [r["joints"] for r in data["joints"]] == list(scaling.JOINTS[:2])
    assert {r["layout"] for r in data["obstacles"]} == {"far", "uniform"}
    for r in data["joints"] + data["obstacles"]:
        assert r["steps"] >= 1 and r["step_ms"]["n"] >= 1
    assert all(np.isfinite(v) for v in data["fits"].values())


def test_cloud_is_seeded_and_clear_of_the_start() -> None:
    for layout in ("far", "uniform"):
        a = scaling.cloud_points(1000, layout)
        assert np.array_equal(a, scaling.cloud_points(1000, layout))
        assert np.all(np.abs(a[:, 1]) >= scaling.GAP)
        assert np.all((a[:, 0] >= scaling.X0) & (a[:, 0] <= scaling.X1))
    far = scaling.cloud_points(1000, "far")
    assert np.array_equal(far[:10], scaling.cloud_points(100, "far")[:10])
    assert np.sum(np.abs(far[:, 1]) < scaling.FAR_Y) == scaling.NEAR_POINTS


def test_sections_keep_the_rest_of_the_doc(tmp_path) -> None:
    doc = tmp_path / "b.md"
    doc.write_text("# B\n\n## Peers\n\n<!-- peers:begin x -->\nP\n<!-- peers:end -->\n")
    bench_common.write_section("speed", "s.py", "## Speed", "one", doc)
    bench_common.write_section("speed", "s.py", "## Speed", "two", doc)
    text = doc.read_text()
    assert "<!-- peers:begin x -->\nP\n<!-- peers:end -->" in text
    assert text.count("## Speed") == 1 and "two" in text and "one" not in text


def test_run_all_knows_the_scripts() -> None:
    for name in run_all.BENCHMARKS:
        if name != "peers":
            assert (BENCH / run_all.SCRIPTS[name]).exists()
    with pytest.raises(SystemExit):
        run_all.main(["--skip", "nothing"])

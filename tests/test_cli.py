"""The command line as a script would use it: files, messages, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytest.importorskip("coal")

SCENE = """
robot: float_arm
obstacles:
  - {center: [2.65, 0.3, 0.0], radius: 0.08}
goals: [[2.4, 0.6, 0.0]]
max_steps: 200
"""


def run(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "vofabrik.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def test_plan_then_check(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    out = tmp_path / "traj.json"
    p = run("plan", str(scene), "-o", str(out))
    assert p.returncode == 0, p.stderr
    assert "reached" in p.stdout
    data = json.loads(out.read_text())
    assert data["points"][0]["time_from_start"] == 0.0
    c = run("check", str(scene), str(out))
    assert c.returncode == 0, c.stdout + c.stderr
    assert c.stdout.startswith("PASS")


def test_check_fails_on_a_tampered_trajectory(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text(SCENE)
    out = tmp_path / "traj.json"
    assert run("plan", str(scene), "-o", str(out)).returncode == 0
    data = json.loads(out.read_text())
    data["points"][5]["positions"][3] = 1.2  # out of limits and a jump
    out.write_text(json.dumps(data))
    c = run("check", str(scene), str(out))
    assert c.returncode == 1
    assert c.stdout.startswith("FAIL") and "limit" in c.stdout


def test_bad_scene_is_exit_2_with_the_field(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text("goals: [[1, 0, 0]]\nobstacles: [{center: [1, 1, 1], radius: -1}]\n")
    p = run("plan", str(scene), "-o", str(tmp_path / "t.json"))
    assert p.returncode == 2
    assert "obstacles[0].radius" in p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "t.json").exists()


def test_unreached_goal_is_exit_1(tmp_path):
    scene = tmp_path / "scene.yaml"
    scene.write_text("goals: [[5, 0, 0]]\n")
    p = run("plan", str(scene), "-o", str(tmp_path / "t.json"))
    assert p.returncode == 1
    assert "unreachable" in p.stdout

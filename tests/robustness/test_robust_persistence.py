"""Nothing lost: atomic trajectory files, interrupted runs written as partial, old/unknown formats.

tests/test_trajectory.py already covers a failing rename, version 99 and the plain ROS shape.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
import tally

import vofabrik
from vofabrik import Trajectory, TrajectoryFileError, cli
from vofabrik.planning.stepper import Stepper
from vofabrik.planning.stopping import StopBetweenSteps
from vofabrik.scene import Scene, Sphere

pytest.importorskip("coal")
pytest.importorskip("pinocchio")

SCENE_YAML = """
robot: arm.urdf
obstacles: [{center: [0.5, 0.3, 0.0], radius: 0.04}]
goals: [[0.5, 0.25, 0.1], [0.55, -0.1, 0.0]]
max_steps: 40
"""


@pytest.fixture
def scene_file(tmp_path):
    (tmp_path / "arm.urdf").write_text(vofabrik.robots.snake_urdf(5, link_length=0.13))
    p = tmp_path / "scene.yaml"
    p.write_text(SCENE_YAML)
    return p


@pytest.fixture(scope="module")
def traj() -> Trajectory:
    arm = vofabrik.robots.snake(5, link_length=0.13)
    return vofabrik.plan(Scene(arm, np.zeros(5), [[0.5, 0.25, 0.1]], max_steps=20))


# ---- atomic writes ----------------------------------------------------------------------------


class _DiskFull:
    """A file object that writes half of what it is given, then fails like a full disk."""

    def __init__(self, fh):
        self.fh = fh

    def write(self, text: str) -> int:
        self.fh.write(text[: len(text) // 2])
        self.fh.flush()
        raise OSError(28, "No space left on device")

    def __getattr__(self, name):
        return getattr(self.fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()


def test_failure_mid_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path, traj, monkeypatch):
    path = tmp_path / "t.json"
    traj.to_json(path)
    before = path.read_bytes()
    real = os.fdopen
    monkeypatch.setattr(os, "fdopen", lambda *a, **k: _DiskFull(real(*a, **k)))
    with pytest.raises(OSError, match="No space"):
        traj.to_json(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]


def test_failure_mid_write_of_a_new_file_leaves_nothing(tmp_path, traj, monkeypatch):
    real = os.fdopen
    monkeypatch.setattr(os, "fdopen", lambda *a, **k: _DiskFull(real(*a, **k)))
    with pytest.raises(OSError):
        traj.to_json(tmp_path / "new.json")
    assert list(tmp_path.iterdir()) == []


def test_a_killed_writer_never_leaves_a_truncated_file(tmp_path):
    """A process rewriting a large trajectory in a loop is SIGKILLed: the file stays whole."""
    path = tmp_path / "big.json"
    script = textwrap.dedent(
        f"""
        import numpy as np, sys
        from vofabrik import Trajectory
        names = tuple(f"j{{k}}" for k in range(60))
        for i in range(10**6):
            q = np.full((3000, 60), float(i))
            Trajectory(names, q, 0.2 * np.arange(3000)).to_json({str(path)!r})
            if i == 0:
                print("first", flush=True)
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        assert p.stdout is not None and p.stdout.readline().strip() == "first"
        time.sleep(1.0)  # a few more rewrites; the kill lands wherever it lands
    finally:
        p.kill()
        p.wait(timeout=60)
    back = Trajectory.from_json(path)  # whole JSON, whichever rewrite it is
    assert back.positions.shape == (3000, 60)
    assert np.all(back.positions == back.positions[0, 0])


# ---- interrupted runs -------------------------------------------------------------------------


def _interrupt_at_step(monkeypatch, k: int, times: int = 1) -> None:
    """A real SIGINT to this process during planning step ``k`` (1-based), ``times`` times
    (the step of :func:`vofabrik.plan`, whichever solver makes it)."""
    real = Stepper.step
    calls = {"n": 0}

    def step(self, q, goal, t):
        calls["n"] += 1
        if calls["n"] == k:
            for _ in range(times):
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.01)  # let the handler run before the next signal
        return real(self, q, goal, t)

    monkeypatch.setattr(Stepper, "step", step)


def _partial_file_ok(path, scene_path, capsys, points: int | None = None) -> dict:
    data = json.loads(path.read_text())
    assert data["partial"] is True
    n = len(data["points"])
    assert len(data["steps"]) == n - 1
    if points is not None:
        assert n == points
    # the part planned so far is itself safe: the check finds no violation but the goals
    rc = cli.main(["check", str(scene_path), str(path)])
    out = capsys.readouterr().out
    assert rc == 1 and "collision" not in out and "limit" not in out, out
    traj = Trajectory.from_json(path)
    scene = vofabrik.load_scene(scene_path)
    assert not tally.problems(scene, traj, count=False)
    return data


def test_ctrl_c_stops_after_the_step_and_writes_a_partial_file(scene_file, monkeypatch, capsys):
    _interrupt_at_step(monkeypatch, 3)
    out = scene_file.parent / "t.json"
    rc = cli.main(["plan", str(scene_file), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 130, err
    assert "interrupted" in err
    data = _partial_file_ok(out, scene_file, capsys, points=4)  # the start and steps 1-3
    assert data["meta"]["stopped"] == "interrupted"


def test_second_ctrl_c_interrupts_at_once_and_the_file_is_still_consistent(
    scene_file, monkeypatch, capsys
):
    _interrupt_at_step(monkeypatch, 3, times=2)
    out = scene_file.parent / "t.json"
    rc = cli.main(["plan", str(scene_file), "-o", str(out)])
    assert rc == 130
    capsys.readouterr()
    _partial_file_ok(out, scene_file, capsys, points=3)  # step 3 was cut short


def test_timeout_writes_a_partial_file(scene_file, capsys):
    out = scene_file.parent / "t.json"
    rc = cli.main(["plan", str(scene_file), "-o", str(out), "--timeout", "1e-9"])
    assert rc == 1
    assert "timeout" in capsys.readouterr().err
    data = _partial_file_ok(out, scene_file, capsys, points=2)  # deadline seen after step 1
    assert data["meta"]["stopped"] == "timeout"


@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf"])
def test_bad_timeout_is_exit_2(scene_file, capsys, bad):
    tally.bad_input("argv")
    rc = cli.main(
        ["plan", str(scene_file), "-o", str(scene_file.parent / "t.json"), "--timeout", bad]
    )
    assert rc == 2
    assert "--timeout" in capsys.readouterr().err
    assert not (scene_file.parent / "t.json").exists()


def test_library_plan_interrupted_mid_step_returns_a_partial_trajectory(monkeypatch):
    _interrupt_at_step(monkeypatch, 2)  # the default handler: KeyboardInterrupt inside step 2
    arm = vofabrik.robots.snake(5, link_length=0.13)
    scene = Scene(arm, np.zeros(5), [[0.5, 0.25, 0.1]], (Sphere([0.5, 0.3, 0.0], 0.04),))
    traj = vofabrik.plan(scene)
    assert traj.partial and len(traj.positions) == 2 and len(traj.steps) == 1
    assert not tally.problems(scene, traj, count=False)


def test_stop_between_steps_restores_the_sigint_handler():
    before = signal.getsignal(signal.SIGINT)
    with StopBetweenSteps(5.0):
        assert signal.getsignal(signal.SIGINT) is not before
    assert signal.getsignal(signal.SIGINT) is before


def test_real_process_ctrl_c_writes_the_partial_file(scene_file):
    """A real process, a real SIGINT (sent by itself during step 3, so no timing is involved)."""
    script = textwrap.dedent(
        f"""
        import os, signal, sys
        from vofabrik import cli
        from vofabrik.planning.stepper import Stepper
        real, n = Stepper.step, [0]
        def step(self, *a):
            n[0] += 1
            if n[0] == 3:
                os.kill(os.getpid(), signal.SIGINT)
            return real(self, *a)
        Stepper.step = step
        sys.exit(cli.main(["plan", {str(scene_file)!r}, "-o", "t.json"]))
        """
    )
    p = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        cwd=scene_file.parent,
        timeout=600,
    )
    assert p.returncode == 130, p.stderr
    assert "Traceback" not in p.stderr
    data = json.loads((scene_file.parent / "t.json").read_text())
    assert data["partial"] is True and len(data["points"]) == 4


# ---- older and unknown formats ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"format_version": 0}, "version 1"),
        ({"format_version": 2}, "newer: upgrade"),
        ({"format_version": "1"}, "format_version"),
        ({"format_version": True}, "format_version"),
        ({"format_version": None}, "format_version"),
        ({"format": "rosbag"}, "format"),
        ({"goals": 5}, "goals"),
        ({"steps": "x"}, "steps"),
        ({"meta": [1, 2]}, "meta"),
        ({"partial": "no"}, "partial"),
    ],
)
def test_unknown_format_versions_and_shapes_are_clear_errors(tmp_path, traj, change, match):
    tally.bad_input("trajectory_json")
    data = traj.to_dict() | change
    p = tmp_path / "t.json"
    p.write_text(json.dumps(data))
    with pytest.raises(TrajectoryFileError, match=match):
        Trajectory.from_json(p)


def test_version_1_without_the_optional_records_reads(tmp_path, traj):
    data = traj.to_dict()
    for key in ("goals", "steps", "partial", "meta", "format"):
        del data[key]
    p = tmp_path / "t.json"
    p.write_text(json.dumps(data))
    back = Trajectory.from_json(p)
    assert back.positions.tobytes() == traj.positions.tobytes()
    assert back.goals == () and back.steps == () and back.partial is False


@pytest.mark.parametrize(
    "point",
    [
        {"positions": [0.0] * 5, "time_from_start": {"sec": "x"}},
        {"positions": [0.0] * 5, "time_from_start": {"sec": None}},
        {"positions": [0.0] * 5, "time_from_start": True},
        {"positions": ["0"] * 5, "time_from_start": 0.0},
        {"positions": [0.0] * 5, "time_from_start": float("nan")},
    ],
)
def test_malformed_ros_points_are_clear_errors(tmp_path, traj, point):
    tally.bad_input("trajectory_json")
    data = traj.to_dict()
    data["points"][0] = point
    p = tmp_path / "t.json"
    p.write_text(json.dumps(data))
    with pytest.raises(TrajectoryFileError, match=r"points\[0\]"):
        Trajectory.from_json(p)


@pytest.mark.parametrize(
    "record",
    [
        {"position": [1, 2, 3], "status": "reached", "steps": float("inf"), "distance": 0.0},
        {"position": [1, 2, 3], "status": "teleported", "steps": 1, "distance": 0.0},
        "reached",
    ],
)
def test_malformed_goal_records_are_clear_errors(tmp_path, traj, record):
    tally.bad_input("trajectory_json")
    data = traj.to_dict()
    data["goals"] = [record]
    data["steps"] = ["moved"] if record == "reached" else data["steps"]
    p = tmp_path / "t.json"
    p.write_text(json.dumps(data))
    with pytest.raises(TrajectoryFileError, match=r"(goals|steps)\[0\]"):
        Trajectory.from_json(p)

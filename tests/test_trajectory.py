"""The trajectory file: round trip, atomic writes, old or broken files."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import vofabrik
from scenes import snake8
from vofabrik import Trajectory, TrajectoryFileError
from vofabrik.scene import Scene


@pytest.fixture(scope="module")
def traj() -> Trajectory:
    arm = snake8()
    return vofabrik.plan(Scene(arm, np.zeros(8), [[1.0, 0.3, 0.1]], max_steps=60))


def test_round_trip(tmp_path, traj):
    path = tmp_path / "t.json"
    traj.to_json(path)
    data = json.loads(path.read_text())
    assert data["joint_names"] == list(traj.joint_names)
    assert data["points"][0]["time_from_start"] == 0.0
    assert len(data["points"]) == len(traj.positions)
    back = Trajectory.from_json(path)
    assert back.positions.tobytes() == traj.positions.tobytes()
    assert back.times.tobytes() == traj.times.tobytes()
    assert back.goals == traj.goals
    assert back.steps == traj.steps


def test_write_is_atomic(tmp_path, traj, monkeypatch):
    path = tmp_path / "t.json"
    path.write_text("previous content")

    def boom(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        traj.to_json(path)
    assert path.read_text() == "previous content"
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]


def test_other_format_version_is_a_clear_error(tmp_path, traj):
    data = traj.to_dict()
    data["format_version"] = 99
    p = tmp_path / "t.json"
    p.write_text(json.dumps(data))
    with pytest.raises(TrajectoryFileError, match="format_version"):
        Trajectory.from_json(p)


def test_plain_ros_shaped_file_reads(tmp_path):
    p = tmp_path / "ros.json"
    p.write_text(
        json.dumps(
            {
                "joint_names": ["a", "b"],
                "points": [
                    {"positions": [0, 0], "time_from_start": {"sec": 0, "nanosec": 0}},
                    {"positions": [0.1, 0.2], "time_from_start": {"sec": 0, "nanosec": 200000000}},
                ],
            }
        )
    )
    t = Trajectory.from_json(p)
    assert t.times[1] == pytest.approx(0.2)


@pytest.mark.parametrize(
    ("content", "field"),
    [
        ("{not json", "file"),
        ("[]", "top level"),
        ('{"format_version": 1}', "joint_names"),
        (
            '{"joint_names": ["a"], "points": [{"positions": [1, 2], "time_from_start": 0}]}',
            r"points\[0\]",
        ),
    ],
)
def test_broken_files(tmp_path, content, field):
    p = tmp_path / "t.json"
    p.write_text(content)
    with pytest.raises(TrajectoryFileError, match=field):
        Trajectory.from_json(p)

"""The parsed-URDF cache: the same robot from the cache as from the parser, nothing stale."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest

import vofabrik
from vofabrik.robot import urdf_cache
from vofabrik.robot.cache import ENV
from vofabrik.robot.robots import snake_urdf


def same_robot(a: vofabrik.Robot, b: vofabrik.Robot) -> bool:
    arrays = ("origins", "axes", "lower", "upper", "velocity")
    caps = ("frame", "a", "b", "radius")
    return (
        all(getattr(a, k).tobytes() == getattr(b, k).tobytes() for k in arrays)
        and all(getattr(a.capsules, k).tobytes() == getattr(b.capsules, k).tobytes() for k in caps)
        and (a.name, a.joint_names, a.link_names) == (b.name, b.joint_names, b.link_names)
        and dict(a.link_frames) == dict(b.link_frames)
        and a.urdf == b.urdf
    )


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV, str(tmp_path))
    return tmp_path


def test_a_cached_chain_is_the_parsed_chain(cache, monkeypatch):
    text = snake_urdf(7, link_length=0.2, limit=0.6)
    parsed = vofabrik.Robot.from_urdf_string(text)  # parsed, then stored
    assert len(list(cache.glob("*.pkl"))) == 1
    import vofabrik.robot.urdf as parser

    def refuse(*args, **kwargs):
        raise AssertionError("parsed again")

    monkeypatch.setattr(parser, "parse_chain", refuse)
    assert same_robot(vofabrik.Robot.from_urdf_string(text), parsed)  # from the cache
    path = cache / "arm.urdf"
    path.write_text(text)
    assert same_robot(vofabrik.Robot.from_urdf(path), parsed)  # a file with the same text


def test_a_changed_urdf_or_chain_is_parsed_anew(cache):
    a = vofabrik.Robot.from_urdf_string(snake_urdf(5, limit=0.6))
    b = vofabrik.Robot.from_urdf_string(snake_urdf(5, limit=0.5))
    assert a.upper[0] == pytest.approx(0.6) and b.upper[0] == pytest.approx(0.5)
    text = snake_urdf(5)
    full = vofabrik.Robot.from_urdf_string(text)
    part = vofabrik.Robot.from_urdf_string(text, tip_link="link_3")
    assert full.n_joints == 5 and part.n_joints == 3
    assert len(list(cache.glob("*.pkl"))) == 4


def test_an_unreadable_cache_file_is_replaced(cache):
    text = snake_urdf(4)
    want = vofabrik.Robot.from_urdf_string(text)
    (f,) = cache.glob("*.pkl")
    f.write_bytes(b"\x80\x05 truncated")
    assert same_robot(vofabrik.Robot.from_urdf_string(text), want)
    assert same_robot(vofabrik.Robot.from_urdf_string(text), want)  # and the file is good again
    assert f.read_bytes() != b"\x80\x05 truncated"


def test_bad_urdfs_are_refused_every_time(cache):
    bad = snake_urdf(3).replace('velocity="1.0"', 'velocity="-1"', 1)
    for _ in range(2):
        with pytest.raises(vofabrik.UrdfError, match="velocity"):
            vofabrik.Robot.from_urdf_string(bad)
    assert not list(cache.glob("*.pkl"))


def test_the_cache_can_be_turned_off(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV, "off")
    assert urdf_cache.cache_dir() is None
    r = vofabrik.Robot.from_urdf_string(snake_urdf(3))
    assert r.n_joints == 3


def test_a_new_process_plans_without_importing_the_parser(cache):
    """The point of the cache: with it warm, a new process's robot and plan need no yourdfpy
    (and so no trimesh), and the plan is the same."""
    code = (
        "import sys, vofabrik\n"
        "from dataclasses import replace\n"
        "s = vofabrik.load_scene('cavity-extended')\n"
        "t = vofabrik.plan(replace(s, max_steps=3))\n"
        "print('yourdfpy' in sys.modules, 'trimesh' in sys.modules, t.positions.tobytes().hex())\n"
    )
    env = {**os.environ, ENV: str(cache)}
    runs = [
        subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
        for _ in range(2)
    ]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr
    first, second = (r.stdout.split() for r in runs)
    assert first[:2] == ["True", "True"]  # parsed: the cache was empty
    assert second[:2] == ["False", "False"]
    assert first[2] == second[2]
    scene = vofabrik.load_scene("cavity-extended")
    assert np.array_equal(
        vofabrik.plan(dataclasses.replace(scene, max_steps=3)).positions,
        np.frombuffer(bytes.fromhex(second[2])).reshape(-1, 19),
    )

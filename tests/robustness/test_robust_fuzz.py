"""Fuzzing the file formats through the command line: mutated scene YAML, URDF and trajectory JSON.

Each mutated input goes through ``vofabrik plan`` and ``vofabrik check`` (``cli.main`` in-process
for speed, and a few real subprocesses). Every input must end in a result (exit 0 or 1) or in a
clear one-line error on stderr with exit code 2; an exception escaping ``main`` (a traceback) is a
crash. Mutations are text-level (cut, duplicate, insert tokens, swap lines, replace numbers, flip
bytes) and structure-level (drop keys, replace values by odd ones, rename tags, change attributes).
"""

from __future__ import annotations

import copy
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import strategies as S
import tally
import yaml
from hypothesis import example, given
from hypothesis import strategies as st
from lxml import etree

import vofabrik
from vofabrik import cli

pytest.importorskip("coal")
pytest.importorskip("pinocchio")

URDF = vofabrik.robots.snake_urdf(4, link_length=0.12, link_radius=0.02, velocity=2.0)
SCENE = {
    "robot": "arm.urdf",
    "start": {"joint_1": 0.1},
    "obstacles": [
        {"center": [0.3, 0.25, 0.0], "radius": 0.04},
        {"center": [0.5, -0.2, 0.1], "radius": 0.03, "velocity": [0.0, 0.02, 0.0]},
        {"type": "box", "center": [0.2, -0.3, 0.0], "size": [0.05, 0.05, 0.05], "cell": 0.05},
        {"type": "capsule", "a": [0.1, 0.3, -0.2], "b": [0.1, 0.3, 0.2], "radius": 0.02},
        {"type": "points", "points": [[0.45, 0.0, 0.3]], "radius": 0.01, "voxel": 0.05},
        {"type": "points", "file": "cloud.npy", "radius": 0.01, "voxel": 0.05},
    ],
    "goals": [[0.44, 0.12, 0.0], [0.42, 0.0, 0.1]],
    "time_step": 0.2,
    "max_speed": 0.1,
    "tolerance": 0.005,
    "margin": 0.01,
    "max_steps": 8,
    "name": "fuzz",
}
CLOUD = np.array([[0.0, -0.35, 0.3], [0.02, -0.35, 0.3]])

ODD_VALUES = [
    None,
    True,
    0,
    -1,
    1e309,
    -1e-320,
    10**30,
    ".nan",
    "",
    "x",
    [],
    {},
    [0],
    [1, 2, 3, 4],
    [[0, 0, 0]],
    {"a": 1},
    math.nan,
    math.inf,
    -math.inf,
    "float_arm",
    "wrapped",
    "../arm.urdf",
    "/dev/null",
]
YAML_TOKENS = [
    ": ",
    "- ",
    "[",
    "]",
    "{",
    "}",
    ",",
    ".nan",
    ".inf",
    "-.inf",
    "~",
    "null",
    "&a ",
    "*a",
    "!!python/object:os.system ",
    "!!binary ",
    "? ",
    "|",
    ">",
    "#",
    "\t",
    "'",
    '"',
    "\\",
    "\x00",
    "\u2028",
    "\ufeff",
    "1e999",
    "-0",
    "0x1F",
    "1_000",
    "true",
]
XML_TOKENS = [
    "<",
    ">",
    "/>",
    "</",
    "&",
    "&amp;",
    "<!--",
    "-->",
    '"',
    "'",
    "=",
    "<![CDATA[",
    "<!DOCTYPE robot [<!ENTITY e 'x'>]>",
    "&e;",
    "\x00",
    "nan",
    "inf",
    "-1",
    " ",
]
NUMBER = re.compile(r"-?\d+\.?\d*(?:e-?\d+)?")
ODD_NUMBERS = [
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "1e999",
    "2",
    "-7",
    "0.000001",
    "123456789",
    "1.5.5",
    "0x10",
    "",
]
ODD_ATTRS = [
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "",
    "1 2",
    "0 0 0",
    "1 2 3 4",
    "abc",
    "1e400",
    "prismatic",
    "floating",
    "planar",
    "fixed",
    "continuous",
    "link_1",
    "base",
    "tip",
]


def _write_seed(d: Path) -> None:
    (d / "arm.urdf").write_text(URDF, encoding="utf-8")
    np.save(d / "cloud.npy", CLOUD)


@pytest.fixture(scope="module")
def seed_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("fuzz_seed")
    _write_seed(d)
    (d / "scene.yaml").write_text(yaml.safe_dump(SCENE), encoding="utf-8")
    rc = cli.main(["plan", str(d / "scene.yaml"), "-o", str(d / "traj.json")])
    assert rc in (0, 1) and (d / "traj.json").is_file()
    return d


# ---- mutations --------------------------------------------------------------------------------


@st.composite
def text_mutation(draw: st.DrawFn, text: str, tokens: list[str]) -> str:
    for _ in range(draw(st.integers(1, 4))):
        n = len(text)
        op = draw(st.sampled_from(["cut", "dup", "insert", "swap", "number", "truncate"]))
        i = draw(st.integers(0, max(0, n - 1)))
        j = min(n, i + draw(st.integers(0, 40)))
        if op == "cut":
            text = text[:i] + text[j:]
        elif op == "dup":
            text = text[:j] + text[i:j] + text[j:]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from(tokens)) + text[i:]
        elif op == "swap":
            lines = text.split("\n")
            a = draw(st.integers(0, len(lines) - 1))
            b = draw(st.integers(0, len(lines) - 1))
            lines[a], lines[b] = lines[b], lines[a]
            text = "\n".join(lines)
        elif op == "number":
            spans = [m.span() for m in NUMBER.finditer(text)]
            if spans:
                a, b = spans[draw(st.integers(0, len(spans) - 1))]
                text = text[:a] + draw(st.sampled_from(ODD_NUMBERS)) + text[b:]
        else:
            text = text[:i]
    return text


def walk(node: object, into: list) -> None:
    """Every dict and list in ``node``, depth first, appended to ``into``."""
    if isinstance(node, dict):
        into.append(node)
        for v in node.values():
            walk(v, into)
    elif isinstance(node, list):
        into.append(node)
        for v in node:
            walk(v, into)


@st.composite
def tree_mutation(draw: st.DrawFn, data: object) -> object:
    """Replace, drop or add one node of a JSON/YAML-like tree, a few times."""
    data = copy.deepcopy(data)
    for _ in range(draw(st.integers(1, 3))):
        parents: list = []

        walk(data, parents)
        if not parents:
            return draw(st.sampled_from(ODD_VALUES))
        node = parents[draw(st.integers(0, len(parents) - 1))]
        keys = list(node) if isinstance(node, dict) else list(range(len(node)))
        op = draw(st.sampled_from(["set", "drop", "add"] if keys else ["add"]))
        value = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
        if op == "add":
            if isinstance(node, dict):
                node[draw(st.sampled_from(["extra", "type", "radius", "velocity", "file"]))] = value
            else:
                node.append(value)
            continue
        key = keys[draw(st.integers(0, len(keys) - 1))]
        if op == "drop":
            del node[key]  # type: ignore[arg-type]
        else:
            node[key] = value  # type: ignore[index]
    return data


@st.composite
def xml_mutation(draw: st.DrawFn, text: str) -> str:
    root = etree.fromstring(text.encode())
    for _ in range(draw(st.integers(1, 3))):
        elements = list(root.iter())
        el = elements[draw(st.integers(0, len(elements) - 1))]
        op = draw(st.sampled_from(["attr", "drop_attr", "drop", "dup", "tag"]))
        if op == "attr" and el.attrib:
            key = draw(st.sampled_from(sorted(el.attrib)))
            el.set(key, draw(st.sampled_from(ODD_ATTRS)))
        elif op == "drop_attr" and el.attrib:
            del el.attrib[draw(st.sampled_from(sorted(el.attrib)))]
        elif op == "drop" and el.getparent() is not None:
            el.getparent().remove(el)
        elif op == "dup" and el.getparent() is not None:
            el.getparent().append(copy.deepcopy(el))
        elif op == "tag":
            el.tag = draw(
                st.sampled_from(
                    [
                        "link",
                        "joint",
                        "limit",
                        "axis",
                        "origin",
                        "cylinder",
                        "box",
                        "sphere",
                        "mesh",
                        "capsule",
                        "geometry",
                        "x",
                    ]
                )
            )
    return etree.tostring(root, encoding="unicode")


# ---- running the command line -----------------------------------------------------------------


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
    """``cli.main(argv)`` in-process; an escaping exception is a crash (a traceback)."""
    import time as _t

    t0 = _t.perf_counter()
    try:
        rc = cli.main(argv)
    except SystemExit as exc:  # argparse
        rc = int(exc.code or 0)
    except BaseException as exc:
        raise tally.crash(f"{argv}: {type(exc).__name__}: {exc}") from exc
    out, err = capsys.readouterr()
    if os.environ.get("FZTRACE"):
        with open(os.environ["FZTRACE"], "a") as fh:
            fh.write(f"{_t.perf_counter() - t0:.2f} {rc} {argv[0]} {err[:200]!r}\n")
    return rc, out, err


def assert_answered(rc: int, err: str, argv: list[str]) -> None:
    assert rc in (0, 1, 2), (rc, argv, err)
    if rc == 2:
        lines = [ln for ln in err.strip().split("\n") if ln]
        assert len(lines) == 1 and lines[0].startswith("vofabrik: error: "), err
        assert "Traceback" not in err


def plan_and_check(d: Path, capsys, kind: str) -> None:
    tally.bad_input(kind)
    out = d / "out.json"
    out.unlink(missing_ok=True)
    argv = ["plan", str(d / "scene.yaml"), "-o", str(out)]
    if os.environ.get("FZTRACE"):  # debugging aid: the input about to run, should it crash hard
        (Path(os.environ["FZTRACE"] + ".pre.yaml")).write_bytes((d / "scene.yaml").read_bytes())
    rc, _, err = run_cli(argv, capsys)
    assert_answered(rc, err, argv)
    if rc == 2:
        assert not out.exists()  # a refused input leaves no file
        return
    data = json.loads(out.read_text(encoding="utf-8"))  # a complete file
    assert data["format_version"] == 1
    argv = ["check", str(d / "scene.yaml"), str(out)]
    if os.environ.get("FZTRACE"):
        import shutil

        shutil.copytree(d, os.environ["FZTRACE"] + ".last", dirs_exist_ok=True)
    rc, stdout, err = run_cli(argv, capsys)
    assert_answered(rc, err, argv)
    # our own output must be readable; the check may refuse a robot it cannot check: more
    # configurations than max_samples, or a URDF that Pinocchio (urdfdom, stricter than our
    # reader: e.g. <limit> without effort) refuses
    assert rc != 2 or "max_samples" in err or "with Pinocchio" in err, err
    assert "collision" not in stdout and "limit" not in stdout, stdout  # no violation


@S.examples(60)
@given(mutated=text_mutation(yaml.safe_dump(SCENE), YAML_TOKENS))
def test_mutated_scene_text(mutated, tmp_path_factory, capsys):
    d = tmp_path_factory.mktemp("fz")
    _write_seed(d)
    (d / "scene.yaml").write_text(mutated, encoding="utf-8")
    plan_and_check(d, capsys, "scene_yaml")


@S.examples(100)
@given(mutated=tree_mutation(SCENE))
def test_mutated_scene_structure(mutated, tmp_path_factory, capsys):
    d = tmp_path_factory.mktemp("fz")
    _write_seed(d)
    try:
        text = yaml.safe_dump(mutated, allow_unicode=True)
    except yaml.YAMLError:
        text = repr(mutated)
    (d / "scene.yaml").write_text(text, encoding="utf-8")
    plan_and_check(d, capsys, "scene_yaml")


@S.examples(100)
@given(mutated=st.one_of(xml_mutation(URDF), text_mutation(URDF, XML_TOKENS)))
@example(
    mutated=URDF.replace('effort="10"', 'effort="nan"', 2)
)  # found: Pinocchio's traceback in check
@example(
    mutated=URDF.replace('<origin xyz="0.06 0 0"', '<origin xyz="0.06 0 123456789"', 2)
)  # unbounded
def test_mutated_urdf(mutated, tmp_path_factory, capsys):
    d = tmp_path_factory.mktemp("fz")
    _write_seed(d)
    (d / "arm.urdf").write_text(mutated, encoding="utf-8")
    (d / "scene.yaml").write_text(yaml.safe_dump(SCENE), encoding="utf-8")
    plan_and_check(d, capsys, "urdf")


@S.examples(80)
@given(data=st.data())
def test_mutated_trajectory(seed_dir, data, tmp_path_factory, capsys):
    good = json.loads((seed_dir / "traj.json").read_text(encoding="utf-8"))
    if data.draw(st.booleans()):
        text = json.dumps(data.draw(tree_mutation(good)))
    else:
        text = data.draw(text_mutation(json.dumps(good, indent=1), YAML_TOKENS))
    d = tmp_path_factory.mktemp("fz")
    (d / "traj.json").write_text(text, encoding="utf-8")
    tally.bad_input("trajectory_json")
    argv = ["check", str(seed_dir / "scene.yaml"), str(d / "traj.json")]
    rc, _, err = run_cli(argv, capsys)
    assert_answered(rc, err, argv)


@S.examples(20)
@given(raw=st.binary(min_size=0, max_size=300))
def test_binary_garbage_as_every_file(raw, tmp_path_factory, capsys):
    d = tmp_path_factory.mktemp("fz")
    _write_seed(d)
    for name in ("scene.yaml", "arm.urdf", "cloud.npy"):
        _write_seed(d)
        (d / "scene.yaml").write_text(yaml.safe_dump(SCENE), encoding="utf-8")
        (d / name).write_bytes(raw)
        plan_and_check(d, capsys, "binary")


@pytest.mark.parametrize(
    "argv",
    [
        ["ik", "nan,0,0"],
        ["ik", "1,2"],
        ["ik", "inf,0,0"],
        ["ik", "0.5,0,0", "--start", "0,0"],
        ["ik", "0.5,0,0", "--start", "nan," * 18 + "nan"],
        ["ik", "0.5,0,0", "--robot", "puma"],
        ["ik", "0.5,0,0", "--robot", "/no/such.urdf"],
        ["plan", "/no/such/scene.yaml", "-o", "t.json"],
        ["plan", "cavity-nowhere", "-o", "t.json"],
        ["check", "cavity-extended", "/no/such/traj.json"],
        ["plan", ".", "-o", "t.json"],
    ],
)
def test_bad_command_lines_are_answered(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    tally.bad_input("argv")
    rc, _, err = run_cli(argv, capsys)
    assert rc == 2, err
    assert_answered(rc, err, argv)


def test_unwritable_output_is_a_clear_error(seed_dir, capsys, tmp_path):
    tally.bad_input("argv")
    for target in (tmp_path / "missing" / "t.json", tmp_path):
        argv = ["plan", str(seed_dir / "scene.yaml"), "-o", str(target)]
        rc, _, err = run_cli(argv, capsys)
        assert rc == 2, err
        assert_answered(rc, err, argv)


def _scene_with(path: tuple, value: object) -> dict:
    data = copy.deepcopy(SCENE)
    node: Any = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ("scene", "trajectory_change"),
    [
        (_scene_with(("obstacles", 4, "type"), []), None),  # unhashable type: a traceback
        (_scene_with(("obstacles", 4, "points", 0, 0), 10**30), None),  # int64 voxel overflow
        (_scene_with(("robot",), "arm.urdf"), ("points", 0, "positions", 0, 1e308)),  # inf steps
    ],
    ids=["type-is-a-list", "point-at-1e30", "position-1e308"],
)
def test_soak_findings_are_answered(scene, trajectory_change, seed_dir, tmp_path, capsys):
    """Inputs the soak run found crashing (now clear errors), kept."""
    tally.bad_input("soak_findings")
    _write_seed(tmp_path)
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(scene), encoding="utf-8")
    if trajectory_change is None:
        plan_and_check(tmp_path, capsys, "scene_yaml")
        return
    data: Any = json.loads((seed_dir / "traj.json").read_text(encoding="utf-8"))
    node = data
    for key in trajectory_change[:-2]:
        node = node[key]
    node[trajectory_change[-2]] = trajectory_change[-1]
    (tmp_path / "traj.json").write_text(json.dumps(data), encoding="utf-8")
    argv = ["check", str(tmp_path / "scene.yaml"), str(tmp_path / "traj.json")]
    rc, _, err = run_cli(argv, capsys)
    assert_answered(rc, err, argv)


# ---- real processes ---------------------------------------------------------------------------

SUBPROCESS_CASES = {
    "malformed YAML": ("scene.yaml", "goals: [[0.4, 0, 0]\n"),
    "NaN in a field": ("scene.yaml", yaml.safe_dump(SCENE).replace("0.005", ".nan")),
    "bad URDF": ("arm.urdf", URDF.replace('type="revolute"', 'type="prismatic"', 1)),
    "truncated URDF": ("arm.urdf", URDF[: len(URDF) // 3]),
    "binary scene": ("scene.yaml", "\udcff\x00\x01garbage"),
}


@pytest.mark.parametrize("case", sorted(SUBPROCESS_CASES))
def test_real_process_prints_one_line_and_exits_2(case, tmp_path):
    tally.bad_input("subprocess")
    _write_seed(tmp_path)
    (tmp_path / "scene.yaml").write_text(yaml.safe_dump(SCENE), encoding="utf-8")
    name, content = SUBPROCESS_CASES[case]
    (tmp_path / name).write_bytes(content.encode("utf-8", "surrogateescape"))
    p = subprocess.run(
        [sys.executable, "-m", "vofabrik.cli", "plan", "scene.yaml", "-o", "t.json"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    assert len(p.stderr.strip().split("\n")) == 1 and p.stderr.startswith("vofabrik: error: ")
    assert not (tmp_path / "t.json").exists()

"""The sweep file (YAML): which runs to plan, each with a stable id.

A sweep names either a list of scenes, or a base scene and a grid of tip targets (one run per
target: a reachability map) or a list of goal sets (one run per set), with optional overrides of
the scenes' settings. Parsing reuses the scene file's reader, so errors look alike: the file, the
field, the reason and the value.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vofabrik.errors import InvalidInputError, JointLimitError
from vofabrik.goal import Goal
from vofabrik.scene.file import (
    BUILTIN_SCENES,
    Reader,
    SceneFileError,
    load_scene,
    read_goal,
    read_start,
)
from vofabrik.scene.scene import Scene, validate_start

TOP_KEYS = {"name", "scene", "scenes", "grid", "goal_sets", "overrides", "check"}
GRID_AXES = ("x", "y", "z")
RANGE_KEYS = {"min", "max", "step", "count"}
#: Scene settings a sweep may override, for every run.
OVERRIDE_KEYS = {"start", "time_step", "max_speed", "tolerance", "margin", "max_steps"}
#: More runs than this in one sweep file is refused (a typo in a step, most likely).
MAX_RUNS = 100_000
#: A goal's direction or orientation in a run: ``("direction", (dx, dy, dz), tolerance)`` or
#: ``("orientation", (w, x, y, z), tolerance)``, unit vectors, the tolerance [rad].
Aim = tuple[str, tuple[float, ...], float]


class SweepFileError(SceneFileError):
    """A sweep file that cannot be used; the message names the file and the field."""


@dataclass(frozen=True, eq=False)
class RunSpec:
    """One planning run of a sweep.

    Attributes:
        index: Position in the sweep file's order (0-based).
        run_id: A key derived from the run's inputs only (scene and its file's content, goals,
            overrides, check): the same run has the same id wherever it sits in the file.
        scene: The scene as the sweep file names it (a path or a built-in name).
        scene_ref: What :func:`vofabrik.load_scene` reads: an absolute path or a built-in name.
        goals: The run's tip goals [m], ``(k, 3)`` as tuples, or None for the scene's own.
        overrides: Scene settings to replace, as ``(key, value)`` pairs sorted by key.
        check: Whether the run's trajectory is checked independently with FCL.
        source: The sweep file (for error messages).
        content: What the run id hashed of the scene: ``"builtin:NAME"``, or ``"sha256:HEX"`` of
            the scene file's bytes when the sweep file was read. A worker checks the file it
            loads against it (see :func:`vofabrik.sweep.runs.scene_for`); empty: not checked.
        aims: Per goal its :data:`Aim` or None (a position goal); None when every goal is a
            position goal.
    """

    index: int
    run_id: str
    scene: str
    scene_ref: str
    goals: tuple[tuple[float, float, float], ...] | None
    overrides: tuple[tuple[str, Any], ...]
    check: bool
    source: str = "<dict>"
    content: str = ""
    aims: tuple[Aim | None, ...] | None = None


@dataclass(frozen=True, eq=False)
class Sweep:
    """A parsed sweep file: its name and its runs, in file order."""

    name: str
    runs: tuple[RunSpec, ...]
    check: bool


class _SweepReader(Reader):
    def fail(self, field: str, value: object, reason: str) -> SweepFileError:
        return SweepFileError(self.source, field, value, reason)


def _scene_ref(r: _SweepReader, field: str, value: object) -> tuple[str, str]:
    """The scene entry as written and what ``load_scene`` reads (a built-in name or a path)."""
    if isinstance(value, str) and value in BUILTIN_SCENES:
        return value, value
    if not isinstance(value, str) or not value:
        raise r.fail(
            field,
            value,
            f"expected a scene file path or a built-in name ({', '.join(BUILTIN_SCENES)})",
        )
    return value, str(r.path(field, value).resolve())


def content_key(ref: str) -> str:
    """``"builtin:NAME"`` for a built-in scene, else ``"sha256:HEX"`` of the file's bytes."""
    if ref in BUILTIN_SCENES:
        return f"builtin:{ref}"
    return "sha256:" + hashlib.sha256(Path(ref).read_bytes()).hexdigest()


def run_id(
    scene: str,
    ref: str,
    goals: Any,
    overrides: Any,
    check: bool,
    content: str | None = None,
    aims: Any = None,
) -> str:
    """A stable 16-hex-digit key of a run's inputs (scene name and content, goals, overrides,
    and the goals' directions or orientations if any has one: a run of position goals keeps
    the id it always had).

    ``content`` is :func:`content_key` of ``ref``, computed here if not given.
    """
    key = {
        "scene": scene,
        "content": content_key(ref) if content is None else content,
        "goals": goals,
        "overrides": overrides,
        "check": check,
    }
    if aims is not None:
        key["aims"] = [None if a is None else [a[0], list(a[1]), a[2]] for a in aims]
    text = json.dumps(key, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _count(r: _SweepReader, field: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise r.fail(field, value, "expected a positive integer")
    return value


def _axis(r: _SweepReader, field: str, value: object) -> tuple[float, ...]:
    """One grid axis [m]: a number, a list of numbers, or {min, max, step} / {min, max, count}."""
    if isinstance(value, list):
        if not value:
            raise r.fail(field, value, "expected a non-empty list of numbers")
        return tuple(r.number(f"{field}[{i}]", v) for i, v in enumerate(value))
    if not isinstance(value, dict):
        return (r.number(field, value),)
    r.keys(field, value, RANGE_KEYS)
    for key in ("min", "max"):
        if key not in value:
            raise r.fail(f"{field}.{key}", None, "required in a range")
    lo, hi = r.number(f"{field}.min", value["min"]), r.number(f"{field}.max", value["max"])
    if hi < lo:
        raise r.fail(f"{field}.max", value["max"], f"must be >= min ({lo})")
    if ("step" in value) == ("count" in value):
        raise r.fail(field, value, "give exactly one of step and count")
    if "count" in value:
        n = _count(r, f"{field}.count", value["count"])
        if n == 1 and hi != lo:
            raise r.fail(f"{field}.count", n, "count 1 needs min == max")
        return tuple(float(v) for v in np.linspace(lo, hi, n))
    step = r.number(f"{field}.step", value["step"], minimum=0.0, strict=True)
    n = math.floor((hi - lo) / step + 1e-9) + 1
    if n > MAX_RUNS:
        raise r.fail(f"{field}.step", step, f"gives {n} values; at most {MAX_RUNS}")
    return tuple(round(lo + k * step, 12) for k in range(n))


def aim_of(goal: Goal) -> Aim:
    """The :data:`Aim` of a direction or orientation goal."""
    if goal.direction is not None:
        return "direction", tuple(float(v) for v in goal.direction), float(goal.angle_tolerance)
    assert goal.orientation is not None
    return "orientation", tuple(float(v) for v in goal.orientation), float(goal.angle_tolerance)


def goal_of(position: Any, aim: Aim) -> Goal:
    """The goal at ``position`` [m] with ``aim``."""
    kind, values, tol = aim
    if kind == "direction":
        return Goal.pointing(position, values, angle_tolerance=tol)
    return Goal.oriented(position, values, angle_tolerance=tol)


def _read_goal(r: _SweepReader, field: str, item: dict) -> Goal | np.ndarray:
    """``item``, a goal mapping as in a scene file's ``goals``, read by the scene file's own
    reader; its errors name ``field`` instead of ``goals[0]``."""
    try:
        return read_goal(r, 0, item)
    except SceneFileError as exc:
        raise r.fail(exc.field.replace("goals[0]", field, 1), exc.value, exc.reason) from None


def _aim(r: _SweepReader, value: dict) -> Aim | None:
    """A grid's ``direction`` (normalised) and ``angle_tolerance`` [rad], or None."""
    keys = [k for k in ("direction", "angle_tolerance") if k in value]
    if not keys:
        return None
    g = _read_goal(r, "grid", {"position": [0.0, 0.0, 0.0], **{k: value[k] for k in keys}})
    assert isinstance(g, Goal)  # (a tolerance alone is refused by the reader)
    return aim_of(g)


def _grid(r: _SweepReader, value: object) -> list[list[list[float]]]:
    """The grid's targets, x slowest and z fastest, each after the ``via`` goals (if any)."""
    if not isinstance(value, dict):
        raise r.fail("grid", value, "expected a mapping with x, y and z")
    r.keys("grid", value, {*GRID_AXES, "via", "direction", "angle_tolerance"})
    via: list[list[float]] = []
    if "via" in value:
        if not isinstance(value["via"], list):
            raise r.fail("grid.via", value["via"], "expected a list of [x, y, z]")
        via = [r.vector(f"grid.via[{i}]", g).tolist() for i, g in enumerate(value["via"])]
    axes = []
    for a in GRID_AXES:
        if a not in value:
            raise r.fail(f"grid.{a}", None, "required: a number, a list or {min, max, step|count}")
        axes.append(_axis(r, f"grid.{a}", value[a]))
    n = math.prod(len(v) for v in axes)
    if n > MAX_RUNS:
        raise r.fail("grid", value, f"gives {n} targets; at most {MAX_RUNS}")
    return [[*via, list(p)] for p in itertools.product(*axes)]


def _set_goal(r: _SweepReader, i: int, k: int, item: object) -> tuple[list[float], Aim | None]:
    """``goal_sets[i][k]``: ``[x, y, z]``, or a mapping as in a scene file's goals (a position
    with a ``direction``, ``orientation`` or ``rpy`` and an ``angle_tolerance``)."""
    field = f"goal_sets[{i}][{k}]"
    if not isinstance(item, dict):
        return r.vector(field, item).tolist(), None
    g = _read_goal(r, field, item)
    if isinstance(g, Goal):
        return g.position.tolist(), aim_of(g)
    return g.tolist(), None


def _goal_sets(
    r: _SweepReader, value: object
) -> tuple[list[list[list[float]]], list[tuple[Aim | None, ...] | None]]:
    """The goal sets' positions, and per set its goals' aims (None: positions only)."""
    if not isinstance(value, list) or not value:
        raise r.fail("goal_sets", value, "expected a non-empty list of goal lists")
    sets, aims = [], []
    for i, gs in enumerate(value):
        if not isinstance(gs, list) or not gs:
            raise r.fail(f"goal_sets[{i}]", gs, "expected a non-empty list of [x, y, z]")
        goals = [_set_goal(r, i, k, g) for k, g in enumerate(gs)]
        sets.append([p for p, _ in goals])
        per = tuple(a for _, a in goals)
        aims.append(per if any(a is not None for a in per) else None)
    return sets, aims


def _overrides(r: _SweepReader, value: object) -> dict[str, Any]:
    """The overrides, type-checked; the start pose is checked against each run's robot."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise r.fail("overrides", value, "expected a mapping of scene settings")
    r.keys("overrides", value, OVERRIDE_KEYS)
    out: dict[str, Any] = {}
    for key, minimum, strict in (
        ("time_step", 0.0, True),
        ("max_speed", 0.0, True),
        ("tolerance", 0.0, True),
        ("margin", 0.0, False),
    ):
        if key in value:
            out[key] = r.number(f"overrides.{key}", value[key], minimum=minimum, strict=strict)
    if "max_steps" in value:
        out["max_steps"] = _count(r, "overrides.max_steps", value["max_steps"])
    if "start" in value:
        start = value["start"]
        if not isinstance(start, (str, list, dict)):
            raise r.fail("overrides.start", start, "expected a pose name, angles or {joint: angle}")
        if isinstance(start, list):
            start = [r.number(f"overrides.start[{i}]", v) for i, v in enumerate(start)]
        if isinstance(start, dict):
            start = {str(k): r.number(f"overrides.start.{k}", v) for k, v in start.items()}
        out["start"] = start
    return out


def apply(
    scene: Scene,
    goals: Any,
    overrides: dict[str, Any],
    source: str = "<dict>",
    aims: tuple[Aim | None, ...] | None = None,
) -> Scene:
    """``scene`` with the run's goals (with their ``aims``, if given; the base scene's own goal
    directions and orientations are dropped with its goals) and overrides; raises
    :class:`SweepFileError` naming them."""
    r = _SweepReader(source, None)
    changes: dict[str, Any] = {k: v for k, v in overrides.items() if k != "start"}
    if "start" in overrides:
        try:
            changes["start"] = read_start(r, scene.robot, overrides["start"])
        except SweepFileError as exc:
            raise r.fail(f"overrides.{exc.field}", exc.value, exc.reason) from None
        if isinstance(overrides["start"], dict):  # joints not named keep the scene's angles
            q = np.array(scene.start)
            for name in overrides["start"]:
                q[scene.robot.joint_index(name)] = changes["start"][scene.robot.joint_index(name)]
            changes["start"] = q
    if goals is not None:
        changes["goals"] = np.array(goals, dtype=np.float64)
        changes["orientations"] = ()
        if aims is not None:
            changes["orientations"] = tuple(
                None if a is None else goal_of(changes["goals"][i], a) for i, a in enumerate(aims)
            )
    if not changes:
        return scene
    try:
        out = replace(scene, **changes)
        validate_start(out)
    except JointLimitError as exc:
        raise r.fail(
            f"overrides.start.{exc.joint}", exc.value, "outside the joint limits"
        ) from None
    except InvalidInputError as exc:
        field = exc.field if exc.field == "goals" else f"overrides.{exc.field}"
        raise r.fail(field, exc.value, str(exc).split(": ", 1)[-1]) from None
    return out


def sweep_from_dict(data: object, source: str = "<dict>", base_dir: Path | None = None) -> Sweep:
    """Parse a sweep from parsed YAML; raises :class:`SweepFileError` naming the field."""
    r = _SweepReader(source, base_dir)
    if not isinstance(data, dict):
        raise r.fail("(top level)", type(data).__name__, "expected a mapping of keys")
    r.keys("(top level)", data, TOP_KEYS)
    check = data.get("check", False)
    if not isinstance(check, bool):
        raise r.fail("check", check, "expected true or false")
    overrides = _overrides(r, data.get("overrides"))
    name = data.get("name", Path(source).stem if source != "<dict>" else "sweep")
    if not isinstance(name, str):
        raise r.fail("name", name, "expected a string")
    if ("scenes" in data) == ("scene" in data):
        raise r.fail("(top level)", sorted(data), "give exactly one of scene and scenes")
    if "scenes" in data:
        for key in ("grid", "goal_sets"):
            if key in data:
                raise r.fail(key, data[key], "needs a base scene (scene: ...), not scenes")
        raw = data["scenes"]
        if not isinstance(raw, list) or not raw:
            raise r.fail("scenes", raw, "expected a non-empty list of scene paths or names")
        entries: list[tuple[Any, str, Any, Any]] = [
            (*_scene_ref(r, f"scenes[{i}]", s), None, None) for i, s in enumerate(raw)
        ]
    else:
        if "grid" in data and "goal_sets" in data:
            raise r.fail("grid", data["grid"], "give at most one of grid and goal_sets")
        scene, ref = _scene_ref(r, "scene", data["scene"])
        apply(load_scene(ref), None, overrides, source)  # a bad base scene fails the file
        aim_lists: list[Any]
        if "grid" in data:
            goal_lists: list[Any] = _grid(r, data["grid"])
            aim = _aim(r, data["grid"])
            per = None if aim is None else (None,) * (len(goal_lists[0]) - 1) + (aim,)
            aim_lists = [per] * len(goal_lists)
        elif "goal_sets" in data:
            goal_lists, aim_lists = _goal_sets(r, data["goal_sets"])
        else:
            goal_lists, aim_lists = [None], [None]
        entries = [(scene, ref, g, a) for g, a in zip(goal_lists, aim_lists)]
    plain = sorted(overrides.items())
    runs = []
    seen: dict[str, int] = {}
    contents: dict[str, str] = {}  # each scene file hashed once
    for i, (scene, ref, goals, aims) in enumerate(entries):
        if ref not in contents:
            contents[ref] = content_key(ref)
        content = contents[ref]
        rid = run_id(scene, ref, goals, plain, check, content, aims)
        if rid in seen:
            field = f"scenes[{i}]" if "scenes" in data else f"goal_sets[{i}]"
            raise r.fail(field, scene, f"the same run as entry {seen[rid]}")
        seen[rid] = i
        g = None if goals is None else tuple(_xyz(p) for p in goals)
        runs.append(RunSpec(i, rid, scene, ref, g, tuple(plain), check, source, content, aims))
    return Sweep(name, tuple(runs), check)


def _xyz(p: Any) -> tuple[float, float, float]:
    """A checked goal position as a tuple of three floats."""
    x, y, z = (float(v) for v in p)
    return x, y, z


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file (YAML); see ``docs/sweep.md``.

    Raises:
        SweepFileError: the file is missing, not YAML, or a field is wrong (the message names
            it); also a base scene that cannot be loaded or does not take the overrides.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepFileError(str(p), "file", str(p), f"cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise SweepFileError(str(p), "file", str(p), "not UTF-8 text") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        what = " ".join(str(exc).split())
        raise SweepFileError(str(p), "file", str(p), f"not valid YAML: {what}") from None
    return sweep_from_dict(data, str(p), p.parent)

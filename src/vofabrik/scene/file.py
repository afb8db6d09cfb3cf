"""The scene file (YAML): parsing and validation, with errors that name the field."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vofabrik.errors import (
    FileFieldError,
    InvalidInputError,
    JointLimitError,
    SrdfError,
    UnknownNameError,
)
from vofabrik.goal import Goal
from vofabrik.robot import robots
from vofabrik.robot.model import Robot
from vofabrik.scene.obstacles import (
    DEFAULT_CELL,
    Box,
    Capsule,
    Mesh,
    Obstacle,
    PointCloud,
    Sphere,
)
from vofabrik.scene.scene import Scene, validate_start
from vofabrik.scene.sensed import Sensor

TOP_KEYS = {
    "robot",
    "base_link",
    "tip_link",
    "srdf",
    "package_dirs",
    "start",
    "obstacles",
    "goals",
    "time_step",
    "max_speed",
    "tolerance",
    "margin",
    "max_steps",
    "name",
    "fallback",
    "sensor",
}
GOAL_KEYS = {"position", "direction", "orientation", "rpy", "angle_tolerance"}
SHAPE_KEYS = {
    "sphere": {"type", "center", "radius", "velocity"},
    "box": {"type", "center", "size", "rpy", "cell"},
    "capsule": {"type", "a", "b", "radius", "cell"},
    "points": {"type", "points", "file", "radius", "voxel"},
    "mesh": {"type", "file", "scale", "offset", "voxel"},
}


class SceneFileError(FileFieldError):
    """A scene file that cannot be used; the message names the file and the field."""


class Reader:
    def __init__(self, source: str, base_dir: Path | None):
        self.source = source
        self.base_dir = base_dir

    def fail(self, field: str, value: object, reason: str) -> SceneFileError:
        return SceneFileError(self.source, field, value, reason)

    def number(
        self, field: str, value: object, *, minimum: float | None = None, strict: bool = False
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(field, value, "expected a number")
        v = float(value)
        if not math.isfinite(v):
            raise self.fail(field, value, "must be finite")
        if minimum is not None and (v < minimum or (strict and v == minimum)):
            raise self.fail(field, value, f"must be {'>' if strict else '>='} {minimum}")
        return v

    def vector(self, field: str, value: object, size: int = 3) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise self.fail(field, value, f"expected a list of {size} numbers")
        return np.array([self.number(f"{field}[{i}]", v) for i, v in enumerate(value)])

    def keys(self, field: str, data: dict, allowed: set[str]) -> None:
        extra = sorted(set(data) - allowed)
        if extra:
            raise self.fail(
                f"{field}.{extra[0]}",
                data[extra[0]],
                f"unknown key; valid keys: {', '.join(sorted(allowed))}",
            )

    def path(self, field: str, value: object) -> Path:
        if not isinstance(value, str) or not value:
            raise self.fail(field, value, "expected a file path")
        p = Path(value)
        if not p.is_absolute() and self.base_dir is not None:
            p = self.base_dir / p
        if not p.is_file():
            raise self.fail(field, value, f"no such file: {p}")
        return p


def _package_dirs(r: Reader, value: object) -> list[Path]:
    """``package_dirs:``: a folder or a list of folders, relative to the scene file."""
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not items:
        raise r.fail("package_dirs", value, "expected a folder or a list of folders")
    out = []
    for i, item in enumerate(items):
        field = "package_dirs" if isinstance(value, str) else f"package_dirs[{i}]"
        if not isinstance(item, str) or not item:
            raise r.fail(field, item, "expected a folder path")
        d = Path(item)
        if not d.is_absolute() and r.base_dir is not None:
            d = r.base_dir / d
        if not d.is_dir():
            raise r.fail(field, item, f"no such folder: {d}")
        out.append(d)
    return out


def _robot(r: Reader, data: dict) -> tuple[Robot, str]:
    spec = data.get("robot", "float_arm")
    if not isinstance(spec, str) or not spec:
        raise r.fail("robot", spec, "expected a built-in name or a URDF path")
    base, tip = data.get("base_link"), data.get("tip_link")
    for key, val in (("base_link", base), ("tip_link", tip)):
        if val is not None and not isinstance(val, str):
            raise r.fail(key, val, "expected a link name")
    if spec in robots.BUILTIN:
        for key in ("base_link", "tip_link", "srdf", "package_dirs"):
            if data.get(key) is not None:
                raise r.fail(key, data[key], f"{key} applies to URDF robots only")
        return robots.BUILTIN[spec](), spec
    if not spec.endswith(".urdf"):
        raise r.fail(
            "robot",
            spec,
            f"unknown robot; built-ins: {sorted(robots.BUILTIN)}, or a path ending in .urdf",
        )
    path = r.path("robot", spec)
    srdf = r.path("srdf", data["srdf"]) if data.get("srdf") is not None else None
    dirs = _package_dirs(r, data["package_dirs"]) if data.get("package_dirs") is not None else None
    try:
        robot = Robot.from_urdf(path, base_link=base, tip_link=tip, srdf=srdf, package_dirs=dirs)
    except UnknownNameError as exc:
        key = "tip_link" if exc.name == tip else "base_link"
        raise r.fail(key, exc.name, str(exc)) from None
    except SrdfError as exc:
        raise r.fail("srdf", data["srdf"], str(exc)) from None
    return robot, spec


def read_start(r: Reader, robot: Robot, value: object) -> np.ndarray:
    if value is None:
        return np.clip(np.zeros(robot.n_joints), robot.lower, robot.upper)
    if isinstance(value, str):
        if value not in robot.homes:
            raise r.fail("start", value, f"unknown pose; valid: {sorted(robot.homes)}")
        return robot.home(value)
    if isinstance(value, list):
        angles = [r.number(f"start[{i}]", v) for i, v in enumerate(value)]
        if len(angles) != robot.n_joints:
            raise r.fail("start", value, f"expected {robot.n_joints} angles")
        return np.array(angles)
    if not isinstance(value, dict):
        raise r.fail("start", value, "expected a pose name, a list of angles or {joint: angle}")
    q = np.zeros(robot.n_joints)
    for name, angle in value.items():
        if name not in robot.joint_names:
            raise r.fail(
                f"start.{name}", angle, f"unknown joint; valid: {', '.join(robot.joint_names)}"
            )
        q[robot.joint_index(name)] = r.number(f"start.{name}", angle)
    return q


def _cloud_points(r: Reader, field: str, path: Path) -> np.ndarray:
    from vofabrik.scene.cloud_io import NonFinite, PointFileError, load_points

    try:
        return load_points(path, NonFinite.REFUSE)[0]
    except PointFileError as exc:
        raise r.fail(field, str(path), f"{exc.field}: {exc.reason}") from None


SENSOR_KEYS = {"frames", "rate", "voxel", "radius"}


def _sensor(r: Reader, value: object) -> Sensor:
    """``sensor: {frames: [FILE, ...], rate: HZ}`` or ``frames: [{time: S, file: FILE}, ...]``."""
    from vofabrik.scene.cloud_io import PointFileError, finite_points, read_points

    f = "sensor"
    if not isinstance(value, dict):
        raise r.fail(f, value, "expected a mapping with frames: [...]")
    r.keys(f, value, SENSOR_KEYS)
    frames = value.get("frames")
    if not isinstance(frames, list) or not frames:
        raise r.fail(f"{f}.frames", frames, "expected a non-empty list of files")
    voxel = r.number(f"{f}.voxel", value.get("voxel", DEFAULT_CELL), minimum=0.0, strict=True)
    radius = r.number(f"{f}.radius", value.get("radius", 0.0), minimum=0.0)
    rate = None
    if "rate" in value:
        rate = r.number(f"{f}.rate", value["rate"], minimum=0.0, strict=True)
    timed = []
    for i, item in enumerate(frames):
        fi = f"{f}.frames[{i}]"
        if isinstance(item, dict):
            r.keys(fi, item, {"time", "file"})
            if "time" not in item or "file" not in item:
                raise r.fail(fi, item, "expected {time: SECONDS, file: PATH}")
            t, path = r.number(f"{fi}.time", item["time"]), r.path(f"{fi}.file", item["file"])
        else:
            if rate is None:
                raise r.fail(f"{f}.rate", None, "required when frames are plain file names")
            t, path = i / rate, r.path(fi, item)
        try:
            pts = read_points(path)
            finite_points(pts, str(path))  # its errors name the file; the sensor counts the NaN
        except PointFileError as exc:
            raise r.fail(fi, str(path), f"{exc.field}: {exc.reason}") from None
        timed.append((t, pts))
    try:
        sensor = Sensor.from_frames(timed, voxel=voxel, radius=radius)
    except InvalidInputError as exc:
        raise r.fail(f"{f}.{exc.field}", exc.value, str(exc).split(": ", 1)[-1]) from None
    sensor.rate = rate
    return sensor


def _obstacle(r: Reader, i: int, item: object) -> Obstacle:
    f = f"obstacles[{i}]"
    if not isinstance(item, dict):
        raise r.fail(f, item, "expected a mapping")
    kind = item.get("type", "sphere")
    if not isinstance(kind, str) or kind not in SHAPE_KEYS:
        raise r.fail(f"{f}.type", kind, f"unknown type; valid: {', '.join(SHAPE_KEYS)}")
    r.keys(f, item, SHAPE_KEYS[kind])
    cell = r.number(f"{f}.cell", item.get("cell", DEFAULT_CELL), minimum=0.0, strict=True)

    def need(key: str) -> Any:
        if key not in item:
            raise r.fail(f"{f}.{key}", None, f"required for type {kind}")
        return item[key]

    if kind == "sphere":
        vel = r.vector(f"{f}.velocity", item["velocity"]) if "velocity" in item else np.zeros(3)
        return Sphere(
            r.vector(f"{f}.center", need("center")),
            r.number(f"{f}.radius", need("radius"), minimum=0.0),
            vel,
        )
    if kind == "box":
        size = r.vector(f"{f}.size", need("size"))
        if np.any(size < 0):
            raise r.fail(f"{f}.size", item["size"], "sides must be >= 0")
        rpy = r.vector(f"{f}.rpy", item["rpy"]) if "rpy" in item else np.zeros(3)
        return Box(r.vector(f"{f}.center", need("center")), size, rpy, cell)
    if kind == "capsule":
        return Capsule(
            r.vector(f"{f}.a", need("a")),
            r.vector(f"{f}.b", need("b")),
            r.number(f"{f}.radius", need("radius"), minimum=0.0),
            cell,
        )
    voxel = r.number(f"{f}.voxel", item.get("voxel", DEFAULT_CELL), minimum=0.0, strict=True)
    if kind == "points":
        if ("points" in item) == ("file" in item):
            raise r.fail(f, item, "give exactly one of points: [[x, y, z], ...] or file: PATH")
        if "points" in item:
            raw = item["points"]
            if not isinstance(raw, list):
                raise r.fail(f"{f}.points", raw, "expected a list of [x, y, z]")
            pts = np.array([r.vector(f"{f}.points[{k}]", p) for k, p in enumerate(raw)])
            src = None
        else:
            path = r.path(f"{f}.file", item["file"])
            pts, src = _cloud_points(r, f"{f}.file", path), str(path)
        radius = r.number(f"{f}.radius", item.get("radius", 0.0), minimum=0.0)
        return PointCloud(pts.reshape(-1, 3), radius, voxel, src)
    path = r.path(f"{f}.file", need("file"))
    scale = r.number(f"{f}.scale", item.get("scale", 1.0), minimum=0.0, strict=True)
    offset = r.vector(f"{f}.offset", item["offset"]) if "offset" in item else np.zeros(3)
    try:
        return Mesh.from_file(path, voxel, scale, offset)
    except Exception as exc:
        raise r.fail(f"{f}.file", str(path), f"cannot read mesh: {exc}") from None


def read_goal(r: Reader, i: int, item: object) -> np.ndarray | Goal:
    """``goals[i]``: a point ``[x, y, z]``, or a mapping with a direction or an orientation."""
    f = f"goals[{i}]"
    if not isinstance(item, dict):
        return r.vector(f, item)
    r.keys(f, item, GOAL_KEYS)
    if "position" not in item:
        raise r.fail(f"{f}.position", None, "required: the tip position [x, y, z]")
    pos = r.vector(f"{f}.position", item["position"])
    given = [k for k in ("direction", "orientation", "rpy") if k in item]
    if len(given) > 1:
        raise r.fail(f"{f}.{given[1]}", item[given[1]], f"give only one of {', '.join(given)}")
    tol = item.get("angle_tolerance")
    if tol is not None:
        tol = r.number(f"{f}.angle_tolerance", tol, minimum=0.0, strict=True)
    if not given:
        if tol is not None:
            raise r.fail(f"{f}.angle_tolerance", tol, "needs a direction or an orientation")
        return pos
    key = given[0]
    size = 3 if key in ("direction", "rpy") else 4
    vec = r.vector(f"{f}.{key}", item[key], size)
    extra = {} if tol is None else {"angle_tolerance": tol}
    try:
        if key == "direction":
            return Goal.pointing(pos, vec, **extra)
        if key == "rpy":
            return Goal.oriented(pos, rpy=vec, **extra)
        return Goal.oriented(pos, vec, **extra)
    except InvalidInputError as exc:
        field = key if exc.field in ("direction", "orientation", "rpy") else exc.field
        raise r.fail(
            f"{f}.{field}", item.get(field, exc.value), str(exc).split(": ", 1)[-1]
        ) from None


def _checked_obstacle(r: Reader, i: int, item: object) -> Obstacle:
    """:func:`_obstacle`, with the shape's own checks (e.g. the cover's size) named by field."""
    try:
        return _obstacle(r, i, item)
    except SceneFileError:
        raise
    except InvalidInputError as exc:
        raise r.fail(
            f"obstacles[{i}].{exc.field}", exc.value, str(exc).split(": ", 1)[-1]
        ) from None


def scene_from_dict(data: object, source: str = "<dict>", base_dir: Path | None = None) -> Scene:
    """Build a :class:`Scene` from parsed YAML; raises :class:`SceneFileError` naming the field."""
    r = Reader(source, base_dir)
    if not isinstance(data, dict):
        raise r.fail("(top level)", type(data).__name__, "expected a mapping of keys")
    r.keys("(top level)", data, TOP_KEYS)
    robot, ref = _robot(r, data)
    start = read_start(r, robot, data.get("start"))
    raw_obs = data.get("obstacles", []) or []
    if not isinstance(raw_obs, list):
        raise r.fail("obstacles", raw_obs, "expected a list")
    obstacles = tuple(_checked_obstacle(r, i, item) for i, item in enumerate(raw_obs))
    raw_goals = data.get("goals")
    if not isinstance(raw_goals, list) or not raw_goals:
        raise r.fail("goals", raw_goals, "expected a non-empty list of [x, y, z]")
    parsed = [read_goal(r, i, g) for i, g in enumerate(raw_goals)]
    goals: Any = parsed
    if not any(isinstance(g, Goal) for g in parsed):
        goals = np.array(parsed)
    opts: dict[str, Any] = {}
    for key, minimum, strict in (
        ("time_step", 0.0, True),
        ("max_speed", 0.0, True),
        ("tolerance", 0.0, True),
        ("margin", 0.0, False),
    ):
        if key in data:
            opts[key] = r.number(key, data[key], minimum=minimum, strict=strict)
    if "max_steps" in data:
        ms = data["max_steps"]
        if isinstance(ms, bool) or not isinstance(ms, int) or ms < 1:
            raise r.fail("max_steps", ms, "expected a positive integer")
        opts["max_steps"] = ms
    if "fallback" in data:
        fb = data["fallback"]
        if fb not in ("rrt", "bridge", "none", False, None):
            raise r.fail("fallback", fb, "expected rrt, bridge or none")
        opts["fallback"] = fb if fb in ("rrt", "bridge") else None
    if "sensor" in data:
        opts["sensor"] = _sensor(r, data["sensor"])
    name = data.get("name", Path(source).stem if source != "<dict>" else "scene")
    if not isinstance(name, str):
        raise r.fail("name", name, "expected a string")
    try:
        scene = Scene(
            robot=robot,
            start=start,
            goals=goals,
            obstacles=obstacles,
            name=name,
            robot_ref=ref,
            **opts,
        )
    except InvalidInputError as exc:
        raise r.fail(exc.field, exc.value, str(exc).split(": ", 1)[-1]) from None
    except JointLimitError as exc:
        raise r.fail(
            f"start.{exc.joint}",
            exc.value,
            f"outside the joint limits [{exc.lower}, {exc.upper}] rad",
        ) from None
    try:
        validate_start(scene)
    except InvalidInputError as exc:
        raise r.fail(exc.field, exc.value, str(exc).split(": ", 1)[-1]) from None
    return scene


def load_scene(path: str | Path) -> Scene:
    """Read a scene file (YAML); see ``docs/scene-format.md``.

    Raises:
        SceneFileError: the file is missing, not YAML, or a field is wrong (the message names it:
            unknown keys, wrong types, NaN, negative radii, unknown joints, a start outside the
            limits or in collision).
    """
    if isinstance(path, str) and path in BUILTIN_SCENES:
        return BUILTIN_SCENES[path]()
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneFileError(str(p), "file", str(p), f"cannot read: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise SceneFileError(str(p), "file", str(p), "not UTF-8 text") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        what = getattr(exc, "problem", None) or " ".join(str(exc).split())
        raise SceneFileError(str(p), "file", str(p), f"not valid YAML{where}: {what}") from None
    return scene_from_dict(data, str(p), p.parent)


def _cavity(home: str):
    def make() -> Scene:
        from vofabrik.scene.builtin import cavity

        return cavity(home)

    return make


#: Scenes available by name wherever a scene path is accepted.
BUILTIN_SCENES = {"cavity-extended": _cavity("extended"), "cavity-wrapped": _cavity("wrapped")}

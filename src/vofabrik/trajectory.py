"""The planned trajectory and its JSON file, shaped like ROS ``trajectory_msgs/JointTrajectory``."""

from __future__ import annotations

import enum
import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vofabrik.errors import InvalidInputError, VofabrikError

FORMAT = "vofabrik-trajectory"
FORMAT_VERSION = 1


class GoalStatus(enum.Enum):
    """Outcome for one goal."""

    REACHED = "reached"
    """The tip came within the tolerance."""
    BLOCKED = "blocked"
    """No safe progress was possible (the tip stalled, or the arm could not stay clear)."""
    UNREACHABLE = "unreachable"
    """The goal is beyond the arm's reach or inside an obstacle."""
    OUT_OF_STEPS = "out_of_steps"
    """The step budget ran out while the tip was still making progress."""
    SKIPPED = "skipped"
    """Not attempted: the run ended at an earlier goal because the arm could not stay safe."""


class GoalMethod(enum.Enum):
    """How the planner approached a goal."""

    LOCAL = "local"
    """VO-FABRIK steps towards the goal only."""
    FALLBACK = "fallback"
    """The local planner stalled; the arm then followed a global tip path (an RRT's waypoints,
    see :mod:`vofabrik.planning.fallback`) with the same VO-FABRIK steps."""
    SEARCH = "search"
    """The local steps stalled; a bounded tree search over tip targets with the same
    differential-IK steps (:mod:`vofabrik.diffik.search`) found a way on (steps ``searched``)."""
    BRIDGE = "bridge"
    """The local planner stalled; the bridge fallback (:mod:`vofabrik.planning.bridge`) took the arm
    there: back out of the passage planned from a home, a joint-space connection, then the
    passage threaded the way it came out (steps ``bridged``)."""


class StepStatus(enum.Enum):
    """What one planning step did."""

    MOVED = "moved"
    """The full tip step was taken."""
    SHORTENED = "shortened"
    """A shorter tip step was taken after the full one failed its check."""
    HELD = "held"
    """No safe move: the arm kept its configuration (which was checked clear)."""
    SEARCHED = "searched"
    """A step of the path the stall search found (:mod:`vofabrik.diffik.search`), checked like
    every step; the search's whole compute time is on its first step, 0 on the others."""
    BRIDGED = "bridged"
    """A step of the bridge fallback (:mod:`vofabrik.planning.bridge`), checked like every step; the
    bridge's whole compute time is on its first step, 0 on the others."""


@dataclass(frozen=True)
class StepRecord:
    """Figures of one planning step (to time ``time`` [s]).

    Attributes:
        goal: Index of the goal being approached.
        status: See :class:`StepStatus`.
        compute_time: Wall time of the step [s], less the time numba spent compiling or
            loading kernels during it (:func:`vofabrik._jit.jit.clock`); the only field that varies
            between runs.
        iterations: FABRIK iterations, over all tries of the step.
        residual: Tip distance to the step's target [m].
        clearance: Smallest clearance over the motion's sub-steps [m].
        joint_displacement: Largest absolute joint change [rad].
        substeps: Configurations checked along the motion.
        angle_error: For a goal with a direction or orientation, the tip's angle error to it
            after the step [rad]; None (and absent from the file) otherwise.
        solver: The step's solver, ``"diffik"`` or ``"vo-fabrik"`` (:func:`vofabrik.plan`'s
            ``solver``); None (and absent from the file) for the fallbacks' steps.
    """

    time: float
    goal: int
    status: StepStatus
    compute_time: float
    iterations: int
    residual: float
    clearance: float
    joint_displacement: float
    substeps: int
    angle_error: float | None = None
    solver: str | None = None


@dataclass(frozen=True)
class GoalRecord:
    """Outcome for one goal: position [m], status, steps spent and final tip distance [m].

    For a goal with a direction (unit, base frame) or an orientation (quaternion ``w, x, y, z``)
    these are kept too, with its ``angle_tolerance`` and the final ``angle_error`` [rad]; they
    are None (and absent from the file) for a position-only goal.

    ``method`` says whether a global tip path was followed (see :class:`GoalMethod`); ``reason``
    says why a goal is not reached (empty when reached or skipped).
    """

    position: tuple[float, float, float]
    status: GoalStatus
    steps: int
    distance: float
    direction: tuple[float, float, float] | None = None
    orientation: tuple[float, float, float, float] | None = None
    angle_tolerance: float | None = None
    angle_error: float | None = None
    method: GoalMethod = GoalMethod.LOCAL
    reason: str = ""


#: Record fields written only when set (the position-only files stay as they were).
_OPTIONAL = frozenset({"direction", "orientation", "angle_tolerance", "angle_error", "solver"})


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A planned joint trajectory.

    Attributes:
        joint_names: The joints, in the order of ``positions``' columns.
        positions: Configurations [rad], ``(k, n)``; row 0 is the start.
        times: Time from start of each row [s], ``(k,)``; ``times[0] = 0``.
        goals: One record per goal of the scene.
        steps: One record per planning step (``k - 1`` of them).
        partial: True when the run was interrupted before it finished.
        meta: Free-form facts about the run (scene name, settings, versions).
    """

    joint_names: tuple[str, ...]
    positions: np.ndarray
    times: np.ndarray
    goals: tuple[GoalRecord, ...] = ()
    steps: tuple[StepRecord, ...] = ()
    partial: bool = False
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        pos = np.array(self.positions, dtype=np.float64).reshape(-1, len(self.joint_names))
        times = np.array(self.times, dtype=np.float64).reshape(-1)
        pos.setflags(write=False)
        times.setflags(write=False)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "times", times)

    @property
    def all_reached(self) -> bool:
        return all(g.status is GoalStatus.REACHED for g in self.goals)

    # ---- JSON ---------------------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        def plain(rec: Any) -> dict[str, Any]:
            d = asdict(rec)
            d["status"] = rec.status.value
            if "method" in d:
                d["method"] = rec.method.value
            return {
                k: (_num(v) if isinstance(v, float) else (list(v) if isinstance(v, tuple) else v))
                for k, v in d.items()
                if not (k in _OPTIONAL and v is None)
            }

        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "joint_names": list(self.joint_names),
            "points": [
                {"positions": [float(v) for v in q], "time_from_start": float(t)}
                for q, t in zip(self.positions, self.times)
            ],
            "goals": [plain(g) | {"position": list(g.position)} for g in self.goals],
            "steps": [plain(s) for s in self.steps],
            "partial": self.partial,
            "meta": self.meta,
        }

    def to_json(self, path: str | Path) -> None:
        """Write the trajectory file atomically (a temporary file renamed into place)."""
        path = Path(path)
        text = json.dumps(self.to_dict(), indent=1, allow_nan=False)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=str(path.parent or "."))
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise

    @classmethod
    def from_dict(cls, data: Any, source: str = "<dict>") -> Trajectory:
        """Read a trajectory dictionary; raises :class:`TrajectoryFileError` naming the field."""
        try:
            return _from_dict(data)
        except TrajectoryFileError as exc:
            raise TrajectoryFileError(exc.field, exc.value, exc.reason, source) from None

    @classmethod
    def from_json(cls, path: str | Path) -> Trajectory:
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise TrajectoryFileError(
                "file", str(path), f"cannot read: {exc.strerror}", str(path)
            ) from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise TrajectoryFileError(
                "file", str(path), f"not valid JSON: {exc}", str(path)
            ) from None
        return cls.from_dict(data, str(path))


def _text(v: object) -> str:
    if not isinstance(v, str):
        raise TypeError(f"reason: expected a string, got {type(v).__name__}")
    return v


def _num(v: float) -> float | None:
    return v if math.isfinite(v) else None


class TrajectoryFileError(InvalidInputError):
    """A trajectory file that cannot be read; names the field."""

    def __init__(self, field: str, value: object, reason: str, source: str = "<dict>"):
        VofabrikError.__init__(self, f"{source}: {field}={value!r}: {reason}")
        self.field = field
        self.value = value
        self.reason = reason


def _goal_orientation(g: dict) -> tuple[Any, Any, Any, Any]:
    """The optional orientation fields of a goal entry (None where absent)."""
    d, o = g.get("direction"), g.get("orientation")
    tol, err = g.get("angle_tolerance"), g.get("angle_error")
    return (
        None if d is None else tuple(float(v) for v in d),
        None if o is None else tuple(float(v) for v in o),
        None if tol is None else float(tol),
        None if err is None else float(err),
    )


def _from_dict(data: Any) -> Trajectory:
    if not isinstance(data, dict):
        raise TrajectoryFileError("(top level)", type(data).__name__, "expected an object")
    if "format" in data and data["format"] != FORMAT:
        raise TrajectoryFileError("format", data["format"], f"not a {FORMAT!r} file")
    version = data.get("format_version", 1 if "points" in data else None)
    if version is None:
        raise TrajectoryFileError("format_version", None, "missing; not a trajectory file")
    if isinstance(version, bool) or version != FORMAT_VERSION:
        newer = isinstance(version, (int, float)) and version > FORMAT_VERSION
        raise TrajectoryFileError(
            "format_version",
            version,
            f"this vofabrik reads version {FORMAT_VERSION}"
            + ("; the file is newer: upgrade vofabrik" if newer else ""),
        )
    for key, kind in (("goals", list), ("steps", list), ("meta", dict), ("partial", bool)):
        if key in data and not isinstance(data[key], kind):
            raise TrajectoryFileError(key, data[key], f"expected {kind.__name__}")
    names = data.get("joint_names")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise TrajectoryFileError("joint_names", names, "expected a list of strings")
    points = data.get("points")
    if not isinstance(points, list) or not points:
        raise TrajectoryFileError("points", points, "expected a non-empty list")
    pos, times = [], []
    for i, pt in enumerate(points):
        if not isinstance(pt, dict):
            raise TrajectoryFileError(f"points[{i}]", pt, "expected an object")
        q = pt.get("positions")
        t = pt.get("time_from_start")
        if not isinstance(q, list) or len(q) != len(names):
            raise TrajectoryFileError(f"points[{i}].positions", q, f"expected {len(names)} numbers")
        try:
            if isinstance(t, dict):  # ROS style {"sec": .., "nanosec": ..}
                t = float(t.get("sec", 0)) + 1e-9 * float(t.get("nanosec", 0))
            if isinstance(t, bool) or any(isinstance(v, (bool, str)) for v in q):
                raise TypeError
            qa = np.array(q, dtype=np.float64)
            ta = float(t)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise TrajectoryFileError(
                f"points[{i}]", pt, "positions and time must be numbers"
            ) from None
        if not np.all(np.isfinite(qa)) or not math.isfinite(ta):
            raise TrajectoryFileError(f"points[{i}]", pt, "must be finite")
        pos.append(qa)
        times.append(ta)
    goals = []
    for i, g in enumerate(data.get("goals", [])):
        try:
            goals.append(
                GoalRecord(
                    tuple(float(v) for v in g["position"]),  # type: ignore[arg-type]
                    GoalStatus(g["status"]),
                    int(g["steps"]),
                    float(g["distance"] if g["distance"] is not None else "nan"),
                    *_goal_orientation(g),
                    method=GoalMethod(g.get("method", "local")),
                    reason=_text(g.get("reason", "")),
                )
            )
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise TrajectoryFileError(f"goals[{i}]", g, f"malformed ({exc})") from None
    steps = []
    for i, s in enumerate(data.get("steps", [])):
        try:
            vals: dict[str, Any] = {k: (math.nan if v is None else v) for k, v in s.items()}
            vals["status"] = StepStatus(vals["status"])
            steps.append(StepRecord(**vals))
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise TrajectoryFileError(f"steps[{i}]", s, f"malformed ({exc})") from None
    return Trajectory(
        tuple(names),
        np.array(pos),
        np.array(times),
        tuple(goals),
        tuple(steps),
        bool(data.get("partial", False)),
        dict(data.get("meta", {})),
    )

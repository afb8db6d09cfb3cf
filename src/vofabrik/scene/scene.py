"""The scene: a robot, its start, obstacles, goals and the planning settings."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.goal import Goal
from vofabrik.robot.model import Robot
from vofabrik.safety import configuration as safety
from vofabrik.scene.obstacles import Obstacle
from vofabrik.scene.sensed import Sensor


@dataclass(frozen=True, eq=False)
class SphereSet:
    """The obstacles as spheres.

    Attributes:
        centers: Centres at time 0 [m], ``(m, 3)``.
        radii: Radii [m], ``(m,)``.
        velocities: Constant velocities [m/s], ``(m, 3)``.
        owner: Index of the obstacle each sphere covers, ``(m,)``.
    """

    centers: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    owner: np.ndarray

    @property
    def moving(self) -> np.ndarray:
        """Mask of the moving spheres, ``(m,)``."""
        return np.any(self.velocities != 0.0, axis=1)

    def at(self, t: float) -> np.ndarray:
        """Centres at time ``t`` [s], ``(m, 3)``."""
        return self.centers + t * self.velocities

    def plus_static(self, centers: np.ndarray, radii: np.ndarray) -> SphereSet:
        """These spheres followed by static ones (``(k, 3)`` [m], ``(k,)`` [m]; owner ``-1``)."""
        k = len(radii)
        return SphereSet(
            np.ascontiguousarray(np.concatenate([self.centers, np.reshape(centers, (k, 3))])),
            np.ascontiguousarray(np.concatenate([self.radii, radii])),
            np.ascontiguousarray(np.concatenate([self.velocities, np.zeros((k, 3))])),
            np.concatenate([self.owner, np.full(k, -1, dtype=np.int64)]),
        )


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "expected a number") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InvalidInputError(
            name, value, "must be finite and " + (">= 0" if allow_zero else "> 0")
        )
    return v


@dataclass(frozen=True, eq=False)
class Scene:
    """Everything a planning run needs.

    Attributes:
        robot: The arm.
        start: Start configuration [rad], ``(n,)``.
        goals: Tip goals visited in order, base frame [m], ``(k, 3)``. May be given as a list
            mixing ``[x, y, z]`` points and :class:`vofabrik.goal.Goal` records; the positions
            land here and the oriented goals in ``orientations``.
        obstacles: Obstacle shapes.
        time_step: Planning step [s].
        max_speed: Tip speed towards the goal [m/s].
        tolerance: A goal is reached when the tip is this close [m].
        margin: Clearance every configuration keeps from obstacles and the arm itself [m].
        max_steps: Step budget per goal.
        name: A label for reports.
        robot_ref: How the scene named its robot (a built-in name or a URDF path).
        orientations: Per goal, its :class:`vofabrik.goal.Goal` when it carries a direction or
            an orientation, else None (``()``: none does).
        fallback: The global tip-path planner used when the local planner stalls at a goal
            (``"rrt"``, see :mod:`vofabrik.planning.fallback`), the bridge that plans the arm back
            out of a passage (``"bridge"``, see :mod:`vofabrik.planning.bridge`), or ``None`` for
            none.
        sensor: Sensed obstacles, polled before each step (:class:`vofabrik.scene.sensed.Sensor`).
    """

    robot: Robot
    start: np.ndarray
    goals: np.ndarray
    obstacles: tuple[Obstacle, ...] = ()
    time_step: float = 0.2
    max_speed: float = 0.1
    tolerance: float = 0.005
    margin: float = 0.01
    max_steps: int = 500
    name: str = "scene"
    robot_ref: str = ""
    meta: dict = field(default_factory=dict)
    orientations: tuple = ()
    fallback: str | None = None
    sensor: Sensor | None = None

    def __post_init__(self) -> None:
        if self.fallback not in (None, "rrt", "bridge"):
            raise InvalidInputError("fallback", self.fallback, "expected rrt, bridge or none")
        start = self.robot.validate_q(self.start, "start")
        start.setflags(write=False)
        object.__setattr__(self, "start", start)
        self._split_goals()
        try:
            goals = np.array(self.goals, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidInputError(
                "goals", self.goals, "expected a list of [x, y, z] points"
            ) from None
        if goals.ndim != 2 or goals.shape[1] != 3:
            raise InvalidInputError("goals", self.goals, "expected a list of [x, y, z] points")
        if not np.all(np.isfinite(goals)):
            raise InvalidInputError("goals", self.goals, "must be finite")
        goals.setflags(write=False)
        object.__setattr__(self, "goals", goals)
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        for i, ob in enumerate(self.obstacles):
            if not isinstance(ob, Obstacle):
                raise InvalidInputError(f"obstacles[{i}]", ob, "expected an obstacle shape")
        if self.sensor is not None and not isinstance(self.sensor, Sensor):
            raise InvalidInputError("sensor", self.sensor, "expected a vofabrik Sensor")
        _positive("time_step", self.time_step)
        _positive("max_speed", self.max_speed)
        _positive("tolerance", self.tolerance)
        _positive("margin", self.margin, allow_zero=True)
        ms = self.max_steps
        if (
            isinstance(ms, bool)
            or not isinstance(ms, (int, float, np.integer, np.floating))
            or not math.isfinite(ms)
            or int(ms) != ms
            or ms < 1
        ):
            raise InvalidInputError("max_steps", ms, "must be a positive integer")
        object.__setattr__(self, "max_steps", int(ms))
        self._check_orientations()

    def _split_goals(self) -> None:
        """Goal records in ``goals``: positions to ``goals``, oriented ones to ``orientations``."""
        raw = self.goals
        if isinstance(raw, np.ndarray) or not any(isinstance(g, Goal) for g in raw):
            return
        if self.orientations:
            raise InvalidInputError(
                "orientations", self.orientations, "give Goal records in goals or orientations"
            )
        specs = tuple(
            g if isinstance(g, Goal) and g.kind.value != "position" else None for g in raw
        )
        pos = [np.asarray(g.position) if isinstance(g, Goal) else g for g in raw]
        object.__setattr__(self, "goals", pos)
        object.__setattr__(self, "orientations", specs if any(specs) else ())

    def _check_orientations(self) -> None:
        specs = tuple(self.orientations)
        if specs and len(specs) != len(self.goals):
            raise InvalidInputError(
                "orientations",
                specs,
                f"expected one entry (a Goal or None) per goal, {len(self.goals)}",
            )
        out = []
        for i, g in enumerate(specs):
            if g is not None and not isinstance(g, Goal):
                raise InvalidInputError(f"orientations[{i}]", g, "expected a Goal or None")
            if g is not None and not np.array_equal(g.position, self.goals[i]):
                g = replace(g, position=np.array(self.goals[i]))  # the goal was moved
            out.append(g)
        object.__setattr__(self, "orientations", tuple(out) if any(out) else ())

    def goal(self, i: int) -> Goal | None:
        """Goal ``i``'s direction or orientation record, or None for a position-only goal."""
        return self.orientations[i] if self.orientations else None

    @cached_property
    def spheres(self) -> SphereSet:
        """All obstacles as covering spheres (computed once)."""
        cs, rs, vs, owner = [], [], [], []
        for i, ob in enumerate(self.obstacles):
            c, r = ob.spheres()
            cs.append(c)
            rs.append(r)
            vs.append(np.broadcast_to(ob.velocity, c.shape))
            owner.append(np.full(len(r), i, dtype=np.int64))
        if not cs:
            z = np.zeros((0, 3))
            return SphereSet(z, np.zeros(0), z, np.zeros(0, dtype=np.int64))
        return SphereSet(
            np.ascontiguousarray(np.concatenate(cs)),
            np.ascontiguousarray(np.concatenate(rs)),
            np.ascontiguousarray(np.concatenate(vs)),
            np.concatenate(owner),
        )


def start_clearance(scene: Scene) -> tuple[float, str]:
    """Clearance of the scene's start configuration [m] and what it is measured to."""
    robot = scene.robot
    s = scene.spheres
    c = robot.capsules
    d, kind, i, k = safety.clearance(
        robot.origins,
        robot.axes,
        c.frame,
        c.a,
        c.b,
        c.radius,
        robot.self_check,
        scene.start,
        s.centers,
        s.radii,
        np.inf,
    )
    if kind < 0:
        return float(d), "nothing"
    links = robot.capsule_links
    if kind == 0:
        return float(d), f"link {links[i]!r} and obstacles[{int(scene.spheres.owner[k])}]"
    return float(d), f"links {links[i]!r} and {links[k]!r}"


def validate_start(scene: Scene) -> None:
    """Raise :class:`InvalidInputError` (field ``start``) unless the start clears the margin."""
    d, what = start_clearance(scene)
    if d < scene.margin:
        raise InvalidInputError(
            "start",
            [round(float(v), 6) for v in scene.start],
            f"in collision: clearance {d:.4f} m between {what} is below the margin "
            f"{scene.margin} m",
        )

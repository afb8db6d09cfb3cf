"""What the independent check (:func:`vofabrik.safety.fcl.check`) reports: its violations and
their kinds, and the report of a trajectory.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field


class ViolationKind(enum.Enum):
    LIMIT = "limit"
    VELOCITY = "velocity"
    COLLISION = "collision"
    SELF_COLLISION = "self_collision"
    TIMING = "timing"
    START = "start"
    GOAL = "goal"
    SENSOR = "sensor"


@dataclass(frozen=True)
class Violation:
    """One failed check: what, where (point index; a fraction for sub-steps) and the detail."""

    kind: ViolationKind
    at: float
    detail: str


@dataclass(frozen=True)
class CheckReport:
    """Result of :func:`check`.

    Attributes:
        ok: True when every check holds (no violation, every goal reached).
        points: Trajectory points checked.
        samples: Configurations checked, sub-steps included.
        distance_queries: FCL distance calls made.
        min_obstacle_clearance: Smallest FCL distance from the arm to an obstacle [m] (``inf``
            when none came within the broad-phase reach).
        min_self_clearance: Smallest FCL distance between non-adjacent links that are not an
            allowed pair [m].
        margin: The scene's margin [m]; a clearance below it is a violation.
        goals_reached: Per goal, whether the tip came within the tolerance (measured here).
        violations: The failed checks (the first 50 of each kind).
        angle_errors: Per goal with a direction or orientation, the tip's angle error [rad] at
            the point that reached it (else the smallest along the trajectory), from Pinocchio's
            frames (the last link's direction, the tip frame's rotation); None for the others.
            Empty when no goal has one.
    """

    ok: bool
    points: int
    samples: int
    distance_queries: int
    min_obstacle_clearance: float
    min_self_clearance: float
    margin: float
    goals_reached: tuple[bool, ...]
    violations: tuple[Violation, ...] = field(default=())
    angle_errors: tuple[float | None, ...] = field(default=())

    def summary(self) -> str:
        verdict = "PASS" if self.ok else "FAIL"
        lines = [
            f"{verdict}: {self.points} points, {self.samples} configurations checked "
            f"({self.distance_queries} FCL distance queries)",
            f"  min clearance to obstacles {self.min_obstacle_clearance:.4f} m, to itself "
            f"{self.min_self_clearance:.4f} m (margin {self.margin} m)",
            f"  goals reached: {sum(self.goals_reached)}/{len(self.goals_reached)}",
        ]
        if self.angle_errors:
            errs = ", ".join("-" if e is None else f"{e:.4f}" for e in self.angle_errors)
            lines.append(f"  goal angle errors [rad]: {errs}")
        lines += [f"  {v.kind.value} at point {v.at:g}: {v.detail}" for v in self.violations[:20]]
        return "\n".join(lines)


#: How :func:`check` records a violation: ``add(kind, at, detail)``.
AddViolation = Callable[[ViolationKind, float, str], None]


class Violations:
    """The violations found, the first 50 of each kind."""

    def __init__(self) -> None:
        self.items: list[Violation] = []

    def add(self, kind: ViolationKind, at: float, detail: str) -> None:
        if sum(v.kind is kind for v in self.items) < 50:
            self.items.append(Violation(kind, at, detail))

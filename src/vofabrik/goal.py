"""Tip goals: a position, optionally with an approach direction or a full orientation.

A :class:`Goal` is a tip position in the base frame [m], alone or with

* a ``direction``: the unit vector the tip's *approach axis* should point along (the direction of
  the last link, from the last joint to the tip: a camera at the tip looks along it), or
* an ``orientation``: the tip frame's rotation in the base frame, a unit quaternion
  ``(w, x, y, z)`` (from ``quaternion=`` or URDF-style ``rpy=``),

with an ``angle_tolerance`` [rad]: the goal is reached when the tip is within the scene's position
tolerance and the angle error within this. Plain points stay plain arrays everywhere else; this
module only adds the oriented kind and the angle arithmetic the solver, planner and checks share.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.geometry.cover import rpy_matrix

#: Default angle tolerance of an oriented goal [rad] (about 2.9°).
ANGLE_TOLERANCE = 0.05
#: A quaternion whose norm is within this of 1 is normalised; farther off it is refused (a typo
#: or another convention, e.g. a rotation vector, rather than rounding).
QUATERNION_SLACK = 1e-3


class GoalKind(enum.Enum):
    """What a goal constrains besides the tip position."""

    POSITION = "position"
    DIRECTION = "direction"
    ORIENTATION = "orientation"


def _vector(value: object, field: str, size: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(field, value, f"expected {size} numbers") from None
    if arr.shape != (size,):
        raise InvalidInputError(field, value, f"expected {size} numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(field, value, "must be finite")
    return arr


def unit_direction(value: object, field: str = "direction") -> np.ndarray:
    """``value`` as a unit 3-vector; :class:`InvalidInputError` for a zero or non-finite one."""
    d = _vector(value, field, 3)
    big = float(np.max(np.abs(d)))
    if not big > 0.0:
        raise InvalidInputError(field, value, "must be a non-zero vector")
    d = d / big  # scaled first: no overflow or underflow in the norm
    return d / float(np.linalg.norm(d))


def unit_quaternion(value: object, field: str = "orientation") -> np.ndarray:
    """``value`` ``(w, x, y, z)`` normalised; refused when its norm is off 1 by more than slack."""
    qv = _vector(value, field, 4)
    norm = float(np.linalg.norm(qv))
    if abs(norm - 1.0) > QUATERNION_SLACK:
        raise InvalidInputError(
            field,
            value,
            f"not a unit quaternion (w, x, y, z): norm {norm:.6g}, expected 1 within "
            f"{QUATERNION_SLACK}",
        )
    qv = qv / norm
    return qv if qv[0] >= 0.0 else -qv


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion ``(w, x, y, z)`` (``w >= 0``) of a rotation matrix ``(3, 3)``."""
    m = np.asarray(R, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    out = np.array(q)
    out /= np.linalg.norm(out)
    return out if out[0] >= 0.0 else -out


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(3, 3)`` of a unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two non-zero 3-vectors [rad], in ``[0, π]`` (accurate near 0 and π)."""
    return float(math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b))))


def rotation_angle(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Angle of the rotation taking ``Ra`` to ``Rb`` (both ``(3, 3)``) [rad], in ``[0, π]``."""
    M = Ra.T @ Rb
    s = 0.5 * math.sqrt(
        (M[2, 1] - M[1, 2]) ** 2 + (M[0, 2] - M[2, 0]) ** 2 + (M[1, 0] - M[0, 1]) ** 2
    )
    c = 0.5 * (M[0, 0] + M[1, 1] + M[2, 2] - 1.0)
    return float(math.atan2(s, c))


def turn_towards(a: np.ndarray, b: np.ndarray, max_angle: float) -> np.ndarray:
    """Unit vector ``a`` turned towards unit ``b`` by at most ``max_angle`` [rad] (great circle).

    When ``a`` and ``b`` are opposite, it turns about any axis perpendicular to ``a``.
    """
    ang = angle_between(a, b)
    if ang <= max_angle:
        return b.copy()
    axis = np.cross(a, b)
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        helper = np.eye(3)[int(np.argmin(np.abs(a)))]
        axis = np.cross(a, helper)
        norm = float(np.linalg.norm(axis))
    k = axis / norm
    c, s = math.cos(max_angle), math.sin(max_angle)
    return a * c + np.cross(k, a) * s + k * float(k @ a) * (1.0 - c)


def slerp_matrix(Ra: np.ndarray, Rb: np.ndarray, max_angle: float) -> np.ndarray:
    """``Ra`` rotated towards ``Rb`` by at most ``max_angle`` [rad] (about their relative axis)."""
    ang = rotation_angle(Ra, Rb)
    if ang <= max_angle:
        return Rb.copy()
    qa, qb = quaternion_from_matrix(Ra), quaternion_from_matrix(Rb)
    if float(qa @ qb) < 0.0:
        qb = -qb
    omega = math.acos(min(1.0, max(-1.0, float(qa @ qb))))
    u = max_angle / ang
    q = (math.sin((1 - u) * omega) * qa + math.sin(u * omega) * qb) / math.sin(omega)
    return quaternion_matrix(q / np.linalg.norm(q))


@dataclass(frozen=True, eq=False)
class Goal:
    """A tip goal (build with :meth:`point`, :meth:`pointing` or :meth:`oriented`).

    Attributes:
        position: Tip position in the base frame [m], ``(3,)``.
        direction: Unit approach direction in the base frame, ``(3,)``, or None.
        orientation: Tip frame rotation, unit quaternion ``(w, x, y, z)`` with ``w >= 0``, or
            None. At most one of ``direction`` and ``orientation`` is set.
        angle_tolerance: Largest angle error that counts as reached [rad], in ``(0, π]``.
    """

    position: np.ndarray
    direction: np.ndarray | None = None
    orientation: np.ndarray | None = None
    angle_tolerance: float = ANGLE_TOLERANCE

    def __post_init__(self) -> None:
        pos = _vector(self.position, "position", 3)
        pos.setflags(write=False)
        object.__setattr__(self, "position", pos)
        if self.direction is not None and self.orientation is not None:
            raise InvalidInputError(
                "direction", self.direction, "give a direction or an orientation, not both"
            )
        if self.direction is not None:
            d = unit_direction(self.direction)
            d.setflags(write=False)
            object.__setattr__(self, "direction", d)
        if self.orientation is not None:
            qv = unit_quaternion(self.orientation)
            qv.setflags(write=False)
            object.__setattr__(self, "orientation", qv)
        tol = self.angle_tolerance
        if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating, np.integer)):
            raise InvalidInputError("angle_tolerance", tol, "expected a number [rad]")
        if not (math.isfinite(tol) and 0.0 < tol <= math.pi):
            raise InvalidInputError("angle_tolerance", tol, "must be in (0, pi] rad")
        object.__setattr__(self, "angle_tolerance", float(tol))

    @classmethod
    def point(cls, position: object) -> Goal:
        """A position-only goal."""
        return cls(position)  # type: ignore[arg-type]

    @classmethod
    def pointing(
        cls, position: object, direction: object, angle_tolerance: float = ANGLE_TOLERANCE
    ) -> Goal:
        """A position with the tip's approach axis along ``direction`` (normalised)."""
        return cls(position, direction=direction, angle_tolerance=angle_tolerance)  # type: ignore[arg-type]

    @classmethod
    def oriented(
        cls,
        position: object,
        quaternion: object | None = None,
        *,
        rpy: object | None = None,
        angle_tolerance: float = ANGLE_TOLERANCE,
    ) -> Goal:
        """A position with a full tip orientation: ``quaternion`` ``(w, x, y, z)`` or URDF ``rpy``.

        ``rpy`` [rad] is the URDF convention: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
        """
        if (quaternion is None) == (rpy is None):
            raise InvalidInputError(
                "orientation", quaternion, "give exactly one of quaternion, rpy"
            )
        if rpy is not None:
            quaternion = quaternion_from_matrix(rpy_matrix(_vector(rpy, "rpy", 3)))
        return cls(position, orientation=quaternion, angle_tolerance=angle_tolerance)  # type: ignore[arg-type]

    @property
    def kind(self) -> GoalKind:
        if self.orientation is not None:
            return GoalKind.ORIENTATION
        if self.direction is not None:
            return GoalKind.DIRECTION
        return GoalKind.POSITION

    @property
    def rotation(self) -> np.ndarray | None:
        """The orientation as a rotation matrix ``(3, 3)``, or None."""
        return None if self.orientation is None else quaternion_matrix(self.orientation)


# ---- the tip's frame on a robot ---------------------------------------------------------------


def approach_axis(origins: np.ndarray) -> tuple[np.ndarray, float]:
    """The last link's direction in the tip frame (unit ``(3,)``) and its length [m].

    ``origins[-1]`` takes the last joint's child frame to the tip frame; the last link runs from
    the last joint's origin to the tip. Length 0 means the robot has no approach axis.
    """
    o = origins[-1]
    t = o[:3, 3]
    length = float(np.linalg.norm(t))
    if length <= 0.0:
        return np.zeros(3), 0.0
    return o[:3, :3].T @ (t / length), length


def roll_axis(axis: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to ``axis`` (deterministic), in the same frame."""
    helper = np.eye(3)[int(np.argmin(np.abs(axis)))]
    v = np.cross(axis, helper)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class TipPose:
    """The tip's position [m] ``(3,)``, approach direction ``(3,)`` and rotation ``(3, 3)``."""

    position: np.ndarray
    direction: np.ndarray
    rotation: np.ndarray


def tip_pose(frames: np.ndarray, axis_local: np.ndarray) -> TipPose:
    """The tip's pose from the chain's frames ``(n + 2, 4, 4)`` (the last one the tip)."""
    T = frames[-1]
    R = np.array(T[:3, :3])
    return TipPose(np.array(T[:3, 3]), R @ axis_local, R)


def angle_error(goal: Goal, pose: TipPose) -> float:
    """The tip's angle error to ``goal`` [rad] (0 for a position-only goal)."""
    if goal.direction is not None:
        return angle_between(pose.direction, goal.direction)
    R = goal.rotation
    if R is not None:
        return rotation_angle(pose.rotation, R)
    return 0.0


def goal_direction(goal: Goal, axis_local: np.ndarray) -> np.ndarray | None:
    """The approach direction ``goal`` asks for (base frame), or None for a position goal."""
    if goal.direction is not None:
        return np.array(goal.direction)
    R = goal.rotation
    return None if R is None else R @ axis_local


@dataclass(frozen=True)
class KernelTargets:
    """What the oriented IK kernel is given (see :func:`vofabrik.ik.vo_orient.oriented_solve`).

    Attributes:
        target: Tip target [m] ``(3,)``.
        wrist: Where the last joint's origin belongs, ``target - L_last d`` [m] ``(3,)``.
        roll_local: A point of the tip frame off its approach axis [m] ``(3,)``; zeros when the
            roll is free (a direction goal).
        roll_goal: Where that point belongs [m] ``(3,)``.
    """

    target: np.ndarray
    wrist: np.ndarray
    roll_local: np.ndarray
    roll_goal: np.ndarray


def kernel_targets(
    target: np.ndarray,
    direction: np.ndarray,
    rotation: np.ndarray | None,
    axis_local: np.ndarray,
    length: float,
) -> KernelTargets:
    """The kernel's targets for a tip at ``target`` [m] along ``direction`` (unit, base frame).

    With a ``rotation`` ``(3, 3)`` (a full orientation; ``direction`` must be ``rotation @
    axis_local``) the roll point is set, at ``length`` from the tip perpendicular to the axis.
    """
    t = np.ascontiguousarray(target, dtype=np.float64)
    wrist = np.ascontiguousarray(t - length * np.asarray(direction, dtype=np.float64))
    if rotation is None:
        return KernelTargets(t, wrist, np.zeros(3), np.zeros(3))
    e = roll_axis(axis_local) * length
    return KernelTargets(t, wrist, np.ascontiguousarray(e), np.ascontiguousarray(t + rotation @ e))

"""Inverse kinematics for a tip position: ``solve_ik``, its result record and status."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from vofabrik import fabrik
from vofabrik.errors import InvalidInputError
from vofabrik.robot.model import Robot

#: Nodes after each joint that pull on it in the forward pass, and the extra weight of the tip
#: (tuned on the Float Arm benchmark: see ``benchmarks/ik_float_arm.py``).
PULL_WINDOW = 4
TIP_WEIGHT = 4.0
#: Iterations without progress after which a solve stops.
STALL_ITER = 50


class IKStatus(enum.Enum):
    """Outcome of an IK solve."""

    CONVERGED = "converged"
    """The tip is within the tolerance of the target."""
    NOT_CONVERGED = "not_converged"
    """The target may be reachable, but the iteration cap or a stall came first."""
    UNREACHABLE = "unreachable"
    """The target is farther from the first joint than the chain's reach."""


@dataclass(frozen=True)
class IKResult:
    """Result of :func:`solve_ik`.

    Attributes:
        q: Configuration [rad], shape ``(n,)``, inside the joint limits exactly.
        status: See :class:`IKStatus`.
        iterations: FABRIK iterations run (a backward and a forward pass each), over all starts.
        residual: Distance from the tip to the target [m].
    """

    q: np.ndarray
    status: IKStatus
    iterations: int
    residual: float

    @property
    def converged(self) -> bool:
        return self.status is IKStatus.CONVERGED


def as_point(value: object, field: str) -> np.ndarray:
    """``value`` as a finite float64 array of shape ``(3,)``, or :class:`InvalidInputError`."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidInputError(field, value, "expected 3 numbers") from None
    if arr.shape != (3,):
        raise InvalidInputError(field, value, f"expected shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(field, value, "must be finite")
    return arr


def solve_ik(
    robot: Robot,
    target: object,
    q0: object | None = None,
    *,
    tol: float = 1e-4,
    max_iter: int = 500,
    restarts: bool = True,
) -> IKResult:
    """Joint-limited FABRIK: a configuration that puts the tip at ``target``.

    Deterministic: the same inputs give the same output bit for bit.

    Args:
        robot: The chain.
        target: Tip goal in the base link's frame [m], shape ``(3,)``.
        q0: Start configuration [rad], ``(n,)``, inside the limits; default all zeros clamped
            into the limits.
        tol: Converged when the tip is this close to the target [m].
        max_iter: Iteration cap per start.
        restarts: When the solve from ``q0`` does not converge, try again from the straight
            chain (clamped into the limits) and from halfway between, and keep the best.

    Returns:
        The best configuration found, always inside the joint limits.

    Raises:
        InvalidInputError: a malformed target, q0, tol or max_iter.
        JointLimitError: q0 outside the limits.
    """
    goal = as_point(target, "target")
    if q0 is None:
        start = np.clip(np.zeros(robot.n_joints), robot.lower, robot.upper)
    else:
        start = robot.validate_q(q0, "q0")
    if not (np.isfinite(tol) and tol > 0):
        raise InvalidInputError("tol", tol, "must be finite and > 0")
    if int(max_iter) != max_iter or max_iter < 0:
        raise InvalidInputError("max_iter", max_iter, "must be a non-negative integer")
    # Deterministic restarts: from q0, then (if that stalls) from the straight chain clamped into
    # the limits and from halfway between; the first that converges wins, else the closest.
    straight = np.clip(np.zeros(robot.n_joints), robot.lower, robot.upper)
    starts = [start] if not restarts else [start, straight, (start + straight) / 2.0]
    total = 0
    best: tuple[np.ndarray, float] | None = None
    for k, s in enumerate(starts):
        if any(np.array_equal(s, prev) for prev in starts[:k]):
            continue
        q, it, res = fabrik.limited_solve(
            robot.origins,
            robot.axes,
            robot.lower,
            robot.upper,
            s,
            goal,
            float(tol),
            int(max_iter),
            STALL_ITER,
            PULL_WINDOW,
            TIP_WEIGHT,
        )
        total += int(it)
        if best is None or res < best[1]:
            best = (q, float(res))
        if res <= tol:
            break
    assert best is not None
    q, res = best
    it = total
    first = robot.origins[0, :3, 3]
    if res <= tol:
        status = IKStatus.CONVERGED
    elif np.linalg.norm(goal - first) > robot.reach:
        status = IKStatus.UNREACHABLE
    else:
        status = IKStatus.NOT_CONVERGED
    q.setflags(write=False)
    return IKResult(q=q, status=status, iterations=int(it), residual=float(res))

"""The result of an IK solve: :class:`IKResult` and its :class:`IKStatus`."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np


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
    """Result of :func:`vofabrik.solve_ik`.

    Attributes:
        q: Configuration [rad], shape ``(n,)``, inside the joint limits exactly.
        status: See :class:`IKStatus`.
        iterations: FABRIK iterations run (a backward and a forward pass each), over all starts.
        residual: Distance from the tip to the target [m].
        angle_error: For a direction or orientation target, the tip's angle error [rad]
            (converged means within ``angle_tolerance`` too); None for a position target.
        clearance: With a scene, the smallest distance from the arm at ``q`` to the scene's
            obstacle spheres and to itself [m]; None without one.
    """

    q: np.ndarray
    status: IKStatus
    iterations: int
    residual: float
    angle_error: float | None = None
    clearance: float | None = None

    @property
    def converged(self) -> bool:
        return self.status is IKStatus.CONVERGED

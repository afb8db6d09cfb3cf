"""Settings of the differential-IK step (:mod:`vofabrik.diffik.step`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vofabrik.diffik import step
from vofabrik.errors import InvalidInputError


@dataclass(frozen=True)
class DiffIKSettings:
    """How the planner's differential-IK step iterates (see :mod:`vofabrik.diffik.step`).

    Attributes:
        iterations: Linearisations per planning step.
        cap: Share of a joint's speed range one iteration may use (``1 / iterations`` lets the
            iterations together use all of it).
        damping: Weight of ``|Δq − Δq_rest|²`` against the tip's squared error [m²/rad²].
        posture: Share of the way to the rest angle that ``Δq_rest`` asks for per iteration.
        detect: Pairs closer than this are constrained [m].
        clearance: Extra distance over the scene's margin that the constraints keep [m].
        gain: Share of a pair's excess distance it may close in one iteration.
        tolerance: The iterations stop when the tip is this close to its target [m].
        min_gain: ... or when an iteration brought it less than this closer [m].
        qp_changes: Most active-set changes of one QP.
        retries: Extra clearance [m] of each further try when a step's motion check fails
            (the first try has none).
    """

    iterations: int = 20
    cap: float = 0.05
    damping: float = 1e-3
    posture: float = 0.05
    detect: float = 0.10
    clearance: float = 0.01
    gain: float = 0.5
    tolerance: float = 5e-4
    min_gain: float = 1e-5
    qp_changes: int = 500
    retries: tuple[float, ...] = (0.01, 0.02)

    def __post_init__(self) -> None:
        if not (isinstance(self.iterations, int) and self.iterations > 0):
            raise InvalidInputError("iterations", self.iterations, "must be a positive integer")
        if not (isinstance(self.qp_changes, int) and self.qp_changes > 0):
            raise InvalidInputError("qp_changes", self.qp_changes, "must be a positive integer")
        for name in ("cap", "damping", "detect", "gain", "tolerance", "min_gain"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInputError(name, v, "must be a positive finite number")
        for name in ("posture", "clearance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise InvalidInputError(name, v, "must be a finite number >= 0")
        for v in self.retries:
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInputError("retries", self.retries, "extra clearances must be > 0")

    def params(self, margin: float, extra: float = 0.0) -> np.ndarray:
        """The kernel's parameter vector for a scene's ``margin`` plus ``extra`` [m]."""
        p = np.empty(11)
        p[step.ITERS] = self.iterations
        p[step.CAP] = self.cap
        p[step.DAMPING] = self.damping
        p[step.POSTURE] = self.posture
        p[step.DETECT] = self.detect + extra
        p[step.DMIN] = margin + self.clearance + extra
        p[step.GAIN] = self.gain
        p[step.TOL] = self.tolerance
        p[step.QP_ITER] = self.qp_changes
        p[step.QP_TOL] = 1e-9
        p[step.GAIN_MIN] = self.min_gain
        return p

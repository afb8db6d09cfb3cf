"""Per-run figures: the paper's Table 1 and more."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vofabrik.trajectory import GoalStatus, StepStatus, Trajectory


@dataclass(frozen=True)
class RunFigures:
    """Figures of one planning run.

    Attributes:
        steps: Planning steps.
        disp_mean, disp_std: Signed joint displacement per step over all joints and steps [rad].
        disp_abs_mean: Mean absolute joint displacement per step [rad].
        time_mean, time_std, time_median, time_p95: Compute time per planning step [s] (the
            steps of the bridge fallback and of the stall search, which compute them all at
            once, are left out; see ``bridge_time`` and ``search_time``).
        goals_reached, goals: Goals reached, and in all.
        min_clearance: Smallest clearance over every step's checked motion [m].
        held: Steps in which the arm held still.
        bridged: Steps of the bridge fallback (see :mod:`vofabrik.planning.bridge`).
        bridge_time: Compute time of the bridge fallback, in all [s].
        searched: Steps of the stall search's paths (see :mod:`vofabrik.diffik.search`).
        search_time: Compute time of the stall searches, in all [s].
        by_solver: Planning steps by the solver that made them (``diffik``, ``vo-fabrik``).
        wall_per_step: Every step's compute time, searches and bridges included, over the
            steps [s].
    """

    steps: int
    disp_mean: float
    disp_std: float
    disp_abs_mean: float
    time_mean: float
    time_std: float
    time_median: float
    time_p95: float
    goals_reached: int
    goals: int
    min_clearance: float
    held: int
    bridged: int = 0
    bridge_time: float = 0.0
    searched: int = 0
    search_time: float = 0.0
    by_solver: tuple[tuple[str, int], ...] = ()
    wall_per_step: float = float("nan")

    @property
    def success(self) -> bool:
        return self.goals_reached == self.goals


def figures(trajectory: Trajectory) -> RunFigures:
    """Compute :class:`RunFigures` for a trajectory."""
    dq = np.diff(trajectory.positions, axis=0)
    bridged = [s for s in trajectory.steps if s.status is StepStatus.BRIDGED]
    searched = [s for s in trajectory.steps if s.status is StepStatus.SEARCHED]
    whole = (StepStatus.BRIDGED, StepStatus.SEARCHED)
    times = np.array([s.compute_time for s in trajectory.steps if s.status not in whole])
    solvers: dict[str, int] = {}
    for s in trajectory.steps:
        if s.solver is not None:
            solvers[s.solver] = solvers.get(s.solver, 0) + 1
    total = sum(s.compute_time for s in trajectory.steps)
    clear = [s.clearance for s in trajectory.steps]

    def stat(fn, arr):
        return float(fn(arr)) if len(arr) else float("nan")

    return RunFigures(
        steps=len(trajectory.steps),
        disp_mean=stat(np.mean, dq),
        disp_std=stat(np.std, dq),
        disp_abs_mean=stat(np.mean, np.abs(dq)),
        time_mean=stat(np.mean, times),
        time_std=stat(np.std, times),
        time_median=stat(np.median, times),
        time_p95=float(np.percentile(times, 95)) if len(times) else float("nan"),
        goals_reached=sum(g.status is GoalStatus.REACHED for g in trajectory.goals),
        goals=len(trajectory.goals),
        min_clearance=min(clear) if clear else float("nan"),
        held=sum(s.status is StepStatus.HELD for s in trajectory.steps),
        bridged=len(bridged),
        bridge_time=float(sum(s.compute_time for s in bridged)),
        searched=len(searched),
        search_time=float(sum(s.compute_time for s in searched)),
        by_solver=tuple(sorted(solvers.items())),
        wall_per_step=total / len(trajectory.steps) if trajectory.steps else float("nan"),
    )

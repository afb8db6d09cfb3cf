"""Whether a goal can be reached at all, and the global fallback's tip path to it."""

from __future__ import annotations

import numpy as np

from vofabrik.planning import fallback as fallback_
from vofabrik.planning.run import Run
from vofabrik.planning.sensing import Sensing
from vofabrik.scene.scene import Scene


def goal_problem(scene: Scene, goal: np.ndarray, run: Run) -> str | None:
    """Why ``goal`` cannot be reached at all, or None."""
    first = scene.robot.origins[0, :3, 3]
    if np.linalg.norm(goal - first) > scene.robot.reach + scene.tolerance:
        return "beyond reach"
    a = run.scene_arr  # the scene's own obstacles: a sensed cloud may move off the goal
    static = np.ones(len(a.radii), dtype=bool)
    static[a.moving] = False
    gap = np.linalg.norm(a.centers[static] - goal, axis=1) - a.radii[static]
    if gap.size and gap.min() < a.cm.tip_radius + scene.margin - scene.tolerance:
        return "inside an obstacle"
    return None


def tip_detour(
    run: Run,
    gi: int,
    q: np.ndarray,
    goal: np.ndarray,
    t: float,
    rrt: fallback_.RRT,
    sensing: Sensing | None,
    tip_paths: list[dict],
) -> fallback_.Detour | str:
    """The global fallback's tip path from ``q`` at ``t`` to the tip position ``goal`` (goal
    ``gi``), its summary appended to ``tip_paths``: a :class:`vofabrik.planning.fallback.Detour` to
    follow, or the reason it failed (``"fallback: ..."``)."""
    now = None  # with a sensor: the run's spheres, the sensed ones too
    if sensing is not None:
        now = (run.arr.centers + t * run.arr.velocities, run.arr.radii)
    path = fallback_.plan_tip_path(run.scene, q, goal, t=t, rrt=rrt, spheres=now)
    tip_paths.append({"goal": gi, "time": t, **path.summary()})
    if path.found:
        return fallback_.Detour(path, rrt.waypoint_tolerance)
    return f"fallback: {path.reason}"

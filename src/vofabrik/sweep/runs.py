"""One run of a sweep: load the scene, plan, optionally check, and make its row.

:func:`execute` is what every worker calls (a local process, a Ray task or the caller's own
process); its result depends only on the :class:`RunSpec`, never on where or when it runs, apart
from the timing columns.
"""

from __future__ import annotations

import json
import math
import time
from functools import lru_cache

import numpy as np

from vofabrik.errors import VofabrikError
from vofabrik.metrics import figures
from vofabrik.planning.planner import plan
from vofabrik.scene.file import load_scene
from vofabrik.scene.scene import Scene
from vofabrik.sweep.spec import RunSpec, apply, content_key
from vofabrik.sweep.table import RunRow, RunStatus
from vofabrik.trajectory import GoalStatus, Trajectory


class SceneChangedError(VofabrikError, ValueError):
    """A run's scene file is not the one its run id was made from.

    It was edited after the sweep file was read, or (on a cluster) the node that ran the task
    has a different file at that path. Not an ``error`` row: the sweep stops, since its run ids
    would no longer describe what was planned.
    """


@lru_cache(maxsize=8)
def _base(ref: str, content: str) -> Scene:
    """The scene ``ref`` names, with the content ``content``; loaded once per process per content.

    Raises:
        SceneChangedError: the file's bytes now hash to something else (``content`` empty:
            not checked).
    """
    if content and not content.startswith("builtin:"):
        try:
            found = content_key(ref)
        except OSError as exc:
            found = f"unreadable ({exc.strerror})"
        if found != content:
            raise SceneChangedError(
                f"{ref}: the scene file is not the one the sweep's run ids were made from "
                f"(now {found[:23]}, expected {content[:23]}): it changed after the sweep file "
                "was read, or this node has another file at that path; run the sweep again"
            )
    return load_scene(ref)


def scene_for(spec: RunSpec) -> Scene:
    """The run's scene: its base scene with the run's goals and the sweep's overrides.

    Raises:
        SceneChangedError: the scene file differs from the one the run id was made from.
    """
    base = _base(spec.scene_ref, spec.content)
    return apply(base, spec.goals, dict(spec.overrides), spec.source, spec.aims)


def _goals_json(goals: np.ndarray | list) -> str:
    return json.dumps([[float(v) for v in g] for g in goals])


def _aim_json(spec: RunSpec) -> str:
    """The last goal's direction or orientation and tolerance as JSON; empty without one."""
    aim = spec.aims[-1] if spec.aims else None
    if aim is None:
        return ""
    return json.dumps({aim[0]: list(aim[1]), "angle_tolerance": aim[2]})


def _error_row(spec: RunSpec, message: str, wall: float) -> RunRow:
    goals = [] if spec.goals is None else [list(g) for g in spec.goals]
    last = goals[-1] if goals else [math.nan] * 3
    nan = math.nan
    return RunRow(
        index=spec.index,
        run_id=spec.run_id,
        scene=spec.scene,
        goals=_goals_json(goals),
        goal_x=float(last[0]),
        goal_y=float(last[1]),
        goal_z=float(last[2]),
        status=RunStatus.ERROR.value,
        goal_status="",
        reached=0,
        goals_total=len(goals),
        steps=0,
        tip_distance_m=nan,
        time_median_ms=nan,
        time_p95_ms=nan,
        min_clearance_m=nan,
        check="",
        check_clearance_m=nan,
        error=message,
        wall_s=wall,
        aim=_aim_json(spec),
    )


def _checked(scene: Scene, traj: Trajectory) -> tuple[str, float]:
    """The FCL check's safety verdict (goals are reported on their own) and its clearance [m]."""
    from vofabrik.safety.fcl import check

    report = check(scene, traj)
    unsafe = [v for v in report.violations if v.kind.value != "goal"]
    return ("fail" if unsafe else "pass"), min(
        report.min_obstacle_clearance, report.min_self_clearance
    )


def row_for(spec: RunSpec, scene: Scene, traj: Trajectory, wall_start: float) -> RunRow:
    """The row of a finished run."""
    fig = figures(traj)
    verdict, check_clearance = _checked(scene, traj) if spec.check else ("", math.nan)
    if verdict == "fail":
        status = RunStatus.CHECK_FAILED
    elif traj.all_reached:
        status = RunStatus.OK
    else:
        status = RunStatus.NOT_REACHED
    last = scene.goals[-1]
    angle = traj.goals[-1].angle_error
    return RunRow(
        index=spec.index,
        run_id=spec.run_id,
        scene=spec.scene,
        goals=_goals_json(scene.goals),
        goal_x=float(last[0]),
        goal_y=float(last[1]),
        goal_z=float(last[2]),
        status=status.value,
        goal_status=";".join(g.status.value for g in traj.goals),
        reached=sum(g.status is GoalStatus.REACHED for g in traj.goals),
        goals_total=len(traj.goals),
        steps=fig.steps,
        tip_distance_m=float(traj.goals[-1].distance),
        time_median_ms=1e3 * fig.time_median,
        time_p95_ms=1e3 * fig.time_p95,
        min_clearance_m=float(fig.min_clearance),
        check=verdict,
        check_clearance_m=float(check_clearance),
        error="",
        wall_s=time.perf_counter() - wall_start,
        aim=_aim_json(spec),
        angle_error_rad=math.nan if angle is None else float(angle),
    )


def execute(spec: RunSpec) -> RunRow:
    """Plan (and check) one run; a bad input becomes an ``error`` row, not an exception.

    Raises:
        KeyboardInterrupt: the run was interrupted (its result is not a finished run).
        SceneChangedError: the scene file is not the one the run id was made from.
    """
    t0 = time.perf_counter()
    try:
        scene = scene_for(spec)
        traj = plan(scene)
        if traj.partial:  # plan() returns a partial trajectory on Ctrl-C: not a result
            raise KeyboardInterrupt
        return row_for(spec, scene, traj, t0)
    except SceneChangedError:
        raise
    except VofabrikError as exc:
        return _error_row(spec, " ".join(str(exc).split()), time.perf_counter() - t0)

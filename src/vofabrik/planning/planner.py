"""The time-stepped VO-FABRIK planner.

Each step of ``time_step``: the tip's truncated velocity obstacle picks the admissible tip velocity
closest to the preferred one (towards the current goal at ``max_speed``); the IK phase
(:mod:`vofabrik.ik.vo`) places the arm, each joint bounded by its limits and its speed limit over
the step; then the new configuration and the straight joint-space motion to it are checked at
sub-steps with the solver's own distance code (:mod:`vofabrik.safety.configuration`). On failure a
shorter tip step is tried, then the arm holds still (after checking that holding is safe against
moving obstacles); when even that fails, the run ends there. Every configuration returned is inside
the limits and clear by the margin, along the motion as well.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vofabrik._jit import jit
from vofabrik.diffik.search import Search, SearchSettings
from vofabrik.diffik.settings import DiffIKSettings
from vofabrik.errors import InvalidInputError
from vofabrik.planning import bridge as bridge_
from vofabrik.planning import fallback as fallback_
from vofabrik.planning.goals import goal_problem, tip_detour
from vofabrik.planning.oriented import OrientedRun, plan_oriented
from vofabrik.planning.run import Run
from vofabrik.planning.sensing import Sensing
from vofabrik.planning.settings import RESOLUTION, SEARCH_AFTER, SOLVERS, STALL_STEPS
from vofabrik.planning.stepper import Stepper
from vofabrik.scene.scene import Scene, validate_start
from vofabrik.scene.sensed import Sensor
from vofabrik.trajectory import (
    GoalMethod,
    GoalRecord,
    GoalStatus,
    StepRecord,
    StepStatus,
    Trajectory,
)


def plan(
    scene: Scene,
    *,
    resolution: float = RESOLUTION,
    on_step: Callable[[StepRecord], None] | None = None,
    fallback: bool | str | fallback_.RRT | bridge_.BridgeSettings | None = None,
    sensor: Sensor | None = None,
    solver: str = "auto",
    diffik: DiffIKSettings | None = None,
    search: bool | SearchSettings = True,
) -> Trajectory:
    """Plan the tip through the scene's goals, in order, with VO-FABRIK.

    Args:
        scene: The scene (its start must be clear by the margin).
        resolution: Largest point motion between checked sub-steps [m].
        on_step: Called after every step (for progress bars).
        fallback: When the local planner stalls at a goal, plan a global tip path
            (:mod:`vofabrik.planning.fallback`) and follow its waypoints with the same VO-FABRIK
            steps: ``True`` or ``"rrt"`` (default settings), an
            :class:`vofabrik.planning.fallback.RRT`, or ``False``; or ``"bridge"`` (or a
            :class:`vofabrik.planning.bridge.BridgeSettings`): plan the arm back out of the
            passage from one of its homes, connect to that through joint space and thread the
            passage the way it came out (:mod:`vofabrik.planning.bridge`); ``None`` (default): as
            the scene says (``scene.fallback``). Every step either adds passes the planner's own
            checks.
        sensor: Sensed obstacles (default the scene's ``sensor``): before each step the frame in
            effect at its start time is voxelised into spheres and planned against, as static
            (see :mod:`vofabrik.scene.sensed`); the frames used are recorded in
            ``meta["sensor"]``, so :func:`vofabrik.check` can verify each step against its frame.
        solver: How a step towards a position goal is made (:data:`SOLVERS`): ``"auto"``
            (differential IK, with VO-FABRIK where the chain is straight and the differential
            step falls short), ``"diffik"`` or ``"vo-fabrik"`` alone. Goals with a direction or
            orientation and the fallbacks' own steps use VO-FABRIK.
        diffik: Settings of the differential-IK step (default :class:`DiffIKSettings`).
        search: When the local steps stall at a goal in a static scene, search a tree of
            differential-IK steps over tip targets for a way on (:mod:`vofabrik.diffik.search`;
            ``True``: default :class:`SearchSettings`; ``False``: never). Not with
            ``solver="vo-fabrik"``. Its work is bounded by a number of steps.

    Returns:
        The trajectory; every configuration in it is inside the joint limits and clear by the
        margin, also along the motion between consecutive points. If interrupted by
        ``KeyboardInterrupt``, the part planned so far is returned with ``partial=True``.

    Raises:
        InvalidInputError: the start is in collision (closer than the margin), or ``resolution``
            is not a positive finite number.
    """
    search_cfg = _checked(resolution, solver, diffik, search)
    validate_start(scene)
    choice = scene.fallback if fallback is None else fallback
    bridge_cfg = bridge_.settings(choice)
    rrt = None if bridge_cfg is not None else fallback_.settings(choice)
    pl = _Planning(scene, resolution, on_step, solver, diffik, search_cfg, rrt, bridge_cfg, sensor)
    partial = False
    try:
        for gi, goal in enumerate(scene.goals):
            pl.goals.append(pl.goal(gi, goal))
    except KeyboardInterrupt:
        partial = True
    return pl.trajectory(partial)


def _checked(
    resolution: float, solver: str, diffik: DiffIKSettings | None, search: bool | SearchSettings
) -> SearchSettings | None:
    """Raise :class:`InvalidInputError` on a bad argument of :func:`plan`; the search settings
    (None: no search)."""
    if not (isinstance(resolution, (int, float)) and math.isfinite(resolution) and resolution > 0):
        raise InvalidInputError("resolution", resolution, "must be a positive finite number [m]")
    if solver not in SOLVERS:
        raise InvalidInputError("solver", solver, f"expected one of {', '.join(SOLVERS)}")
    if diffik is not None and not isinstance(diffik, DiffIKSettings):
        raise InvalidInputError("diffik", diffik, "expected a DiffIKSettings")
    if not isinstance(search, (bool, SearchSettings)):
        raise InvalidInputError("search", search, "expected True, False or a SearchSettings")
    search_cfg = SearchSettings() if search is True else (search or None)
    return None if solver == "vo-fabrik" else search_cfg


@dataclass
class _GoalState:
    """A position goal's progress: its outcome so far and what the stall handling has done."""

    status: GoalStatus | None = None
    steps: int = 0
    method: GoalMethod = GoalMethod.LOCAL
    reason: str = ""
    detour: fallback_.Detour | None = None
    detours: int = 0
    #: the least distance left so far [m], and the steps since it last shrank by 1 mm
    best: float = np.inf
    since: int = 0
    bridged: bool = False
    searched: bool = False

    def restart(self, method: GoalMethod) -> None:
        """A fallback or the search found a way on: the stall count starts again."""
        self.method, self.best, self.since = method, np.inf, 0


class _Planning:
    """One call of :func:`plan`: the run, its stepper and sensing, and the trajectory so far."""

    def __init__(
        self,
        scene: Scene,
        resolution: float,
        on_step: Callable[[StepRecord], None] | None,
        solver: str,
        diffik: DiffIKSettings | None,
        search_cfg: SearchSettings | None,
        rrt: fallback_.RRT | None,
        bridge_cfg: bridge_.BridgeSettings | None,
        sensor: Sensor | None,
    ) -> None:
        self.scene, self.resolution, self.on_step, self.solver = scene, resolution, on_step, solver
        self.search_cfg, self.rrt, self.bridge_cfg = search_cfg, rrt, bridge_cfg
        self.tip_paths: list[dict] = []
        self.bridges: list[dict] = []
        self.searches: list[dict] = []
        self.search_left = search_cfg.plan_steps if search_cfg is not None else 0
        run = OrientedRun(scene, resolution) if scene.orientations else Run(scene, resolution)
        self.run = run
        sensor = sensor if sensor is not None else scene.sensor
        self.stepper = Stepper(run, solver, diffik, sensor)
        self.sensing = Sensing(run, sensor) if sensor is not None else None
        if self.sensing is not None:
            self.sensing.update(0.0)
            self.sensing.validate_start()
        self.q = np.array(scene.start)
        self.tip0 = run.tip(self.q)
        self.t = 0.0
        self.positions = [self.q.copy()]
        self.times = [0.0]
        self.steps: list[StepRecord] = []
        self.goals: list[GoalRecord] = []
        self.ended = False

    def push(self, q_new: np.ndarray, rec: StepRecord) -> None:
        """Append a step to the trajectory; ``q_new`` becomes the configuration."""
        self.positions.append(q_new.copy())
        self.times.append(rec.time)
        self.steps.append(rec)
        if self.on_step is not None:
            self.on_step(rec)
        self.q = q_new

    def goal(self, gi: int, goal: np.ndarray) -> GoalRecord:
        """Plan to goal ``gi`` (its position ``goal``) from where the trajectory is; its record."""
        run, scene = self.run, self.scene
        spec = scene.goal(gi)
        if spec is not None and isinstance(run, OrientedRun):
            out = (self.positions, self.times, self.steps)
            self.q, self.t, self.ended, rec = plan_oriented(
                run, gi, spec, self.q, self.t, self.ended, out, self.on_step, self.sensing,
                self.rrt, self.tip_paths, self.bridge_cfg is not None,
            )  # fmt: skip
            return rec
        if self.ended:
            dist = float(np.linalg.norm(run.tip(self.q) - goal))
            return GoalRecord(tuple(goal.tolist()), GoalStatus.SKIPPED, 0, dist)
        g = _GoalState()
        problem = goal_problem(scene, goal, run)
        if problem:
            g.status, g.reason = GoalStatus.UNREACHABLE, problem
        while g.status is None:
            self.advance(gi, goal, g)
        dist = float(np.linalg.norm(run.tip(self.q) - goal))
        return GoalRecord(
            tuple(goal.tolist()), g.status, g.steps, dist, method=g.method, reason=g.reason
        )

    def advance(self, gi: int, goal: np.ndarray, g: _GoalState) -> None:
        """One turn of the goal's loop: the goal's outcome, the stall handling or a step."""
        run, scene = self.run, self.scene
        dist = float(np.linalg.norm(run.tip(self.q) - goal))
        target = goal if g.detour is None else g.detour.target(run.tip(self.q))
        left = dist if g.detour is None else g.detour.remaining(run.tip(self.q))
        if dist <= scene.tolerance:
            g.status = GoalStatus.REACHED
        elif g.steps >= scene.max_steps:
            g.status = GoalStatus.OUT_OF_STEPS
        elif left < g.best - 1e-3:
            g.best, g.since = left, 0
            self.step(gi, target, g)
        elif g.since >= SEARCH_AFTER and self.may_search(g):
            self.search(gi, goal, g)
        elif g.since >= STALL_STEPS:
            self.stalled(gi, goal, g)
        else:
            self.step(gi, target, g)

    def may_search(self, g: _GoalState) -> bool:
        """Whether the stall search may run now (once per goal, local steps, a static scene)."""
        return (
            not g.searched
            and g.detour is None
            and self.search_cfg is not None
            and self.search_left > 0
            and self.stepper.diff is not None
            and len(self.run.scene_arr.moving) == 0
            and self.sensing is None
        )

    def step(self, gi: int, target: np.ndarray, g: _GoalState) -> None:
        """One step of the stepper towards ``target``; the run ends if the arm cannot stay clear."""
        if self.sensing is not None:
            self.sensing.update(self.t)
        t0 = jit.clock()
        out = self.stepper.step(self.q, target, self.t)
        elapsed = jit.clock() - t0
        if out is None:
            g.status, g.reason = GoalStatus.BLOCKED, "the arm could not stay clear"
            self.ended = True
            return
        q_new, st, iters, resid, clear, sub, used = out
        self.t = self.t + self.scene.time_step
        dq = float(np.max(np.abs(q_new - self.q)))
        self.push(
            q_new, StepRecord(self.t, gi, st, elapsed, iters, resid, clear, dq, sub, solver=used)
        )
        if self.sensing is not None:
            self.sensing.commit()
        g.steps += 1
        g.since += 1

    def search(self, gi: int, goal: np.ndarray, g: _GoalState) -> None:
        """The stall search (:mod:`vofabrik.diffik.search`) and the steps of the path it found."""
        assert self.search_cfg is not None and self.stepper.diff is not None
        scene = self.scene
        g.searched = True
        t0 = jit.clock()
        step_len = scene.max_speed * scene.time_step
        searcher = Search(
            self.stepper.diff, self.run.tip, step_len, scene.tolerance, self.search_cfg,
            self.search_left,
        )  # fmt: skip
        sres = searcher.run(self.q, goal, self.t)
        self.search_left -= sres.solved
        elapsed = jit.clock() - t0
        self.searches.append(
            {"goal": gi, "time": self.t, "found": sres.found, "steps_solved": sres.solved,
             "nodes": sres.nodes, "path": len(sres.path), "compute_time": elapsed}
        )  # fmt: skip
        for k, sstep in enumerate(sres.path):
            self.t = self.t + scene.time_step
            dq = float(np.max(np.abs(sstep.q - self.q)))
            rec = StepRecord(
                self.t, gi, StepStatus.SEARCHED, elapsed if k == 0 else 0.0, sstep.iterations,
                sstep.residual, sstep.clearance, dq, sstep.substeps, solver="diffik",
            )  # fmt: skip
            self.push(sstep.q, rec)
            g.steps += 1
        if sres.found:
            g.restart(GoalMethod.SEARCH)

    def stalled(self, gi: int, goal: np.ndarray, g: _GoalState) -> None:
        """The local steps stalled: a global tip path, else the bridge, else the goal is
        blocked."""
        rrt, bridge_cfg = self.rrt, self.bridge_cfg
        if rrt is not None and g.detours < rrt.tries:  # a global tip path from here
            g.detours += 1
            found = tip_detour(
                self.run, gi, self.q, goal, self.t, rrt, self.sensing, self.tip_paths
            )
            if not isinstance(found, str):
                g.detour = found
                g.restart(GoalMethod.FALLBACK)
                return
            g.reason = found
        if bridge_cfg is not None and self.sensing is not None:
            g.reason = "bridge: it needs a static scene, and a sensor is attached"
        elif bridge_cfg is not None and not g.bridged:  # back out, then thread in
            g.bridged = True
            if self.bridge(gi, goal, bridge_cfg, g):
                return
        g.status = GoalStatus.BLOCKED
        g.reason = g.reason or ("stalled" if g.detour is None else "stalled on the tip path")

    def bridge(self, gi: int, goal: np.ndarray, cfg: bridge_.BridgeSettings, g: _GoalState) -> bool:
        """The bridge fallback from the stalled configuration; whether it found a path (whose
        steps are then in the trajectory)."""
        scene = self.scene
        retreat = [*scene.goals[:gi][::-1], self.tip0]
        t0 = jit.clock()
        res = bridge_.plan_bridge(self.run, self.q, goal, self.t, retreat, cfg)
        elapsed = jit.clock() - t0
        self.bridges.append({"goal": gi, "time": self.t, **res.summary(elapsed)})
        if res.status is not bridge_.BridgeStatus.FOUND:
            g.reason = f"bridge: {res.reason}"
            return False
        for k, q_new in enumerate(res.path):
            self.t = self.t + scene.time_step
            dq = float(np.max(np.abs(q_new - self.q)))
            cpu = elapsed if k == 0 else 0.0
            clear, sub = float(res.clearances[k]), int(res.checked[k])
            self.push(
                q_new, StepRecord(self.t, gi, StepStatus.BRIDGED, cpu, 0, 0.0, clear, dq, sub)
            )
            g.steps += 1
        g.restart(GoalMethod.BRIDGE)
        return True

    def trajectory(self, partial: bool) -> Trajectory:
        """The trajectory planned (``partial``: interrupted), with its metadata."""
        scene = self.scene
        meta = {
            "scene": scene.name,
            "robot": scene.robot_ref or scene.robot.name,
            "time_step": scene.time_step,
            "margin": scene.margin,
            "tolerance": scene.tolerance,
            "max_speed": scene.max_speed,
            "resolution": self.resolution,
            "solver": self.solver,
        }
        if self.rrt is not None:
            meta["fallback"] = {"method": "rrt", "seed": self.rrt.seed, "tip_paths": self.tip_paths}
        if self.sensing is not None:
            meta["sensor"] = self.sensing.record(len(self.steps))
        if self.bridge_cfg is not None:
            meta["fallback"] = {
                "method": "bridge", "seed": self.bridge_cfg.seed, "bridges": self.bridges
            }  # fmt: skip
        if self.searches:
            meta["search"] = self.searches
        return Trajectory(
            scene.robot.joint_names,
            np.array(self.positions),
            np.array(self.times),
            tuple(self.goals),
            tuple(self.steps),
            partial,
            meta,
        )

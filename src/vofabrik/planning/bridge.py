"""Through a narrow passage by planning it backwards: the bridge fallback.

The planner's steps are local. An arm coiled in front of a wall cannot push its tip through an
opening when its slack sits in a curl whose joints are at their limits: every move that would
unwind the curl first takes the tip back (on the wrapped Float Arm even a box-constrained
damped-least-squares step gets a fraction of the tip motion asked for). Pulling an arm *out*
of a passage is easier: FABRIK retracts a threaded arm along its own line, and the slack it makes
can be paid out again. So, when the planner is blocked at a goal, :func:`plan_bridge`

1. finds a configuration with the tip at the goal: it plans there, with the planner's own steps,
   from each of the robot's named homes (and the zero configuration) that is clear in the scene;
2. plans *backwards* from there: the planner's steps pull the tip towards where the arm is stuck,
   choosing among the IK variants the least strained one (``Run(relieve=True)``) so that the
   slack spreads over the chain; this ends at a configuration ``R`` out of the passage;
3. connects the stuck configuration to ``R`` through joint space with a seeded RRT-Connect
   (Kuffner & LaValle 2000) whose every edge passes the planner's motion check, shortcuts it,
   and cuts it into steps within each joint's speed limit and the tip's speed;
4. returns the connection followed by the backward plan reversed: the arm goes to ``R`` and then
   threads the passage the way it was pulled out.

Every step returned is checked again with the planner's motion check at its own time (limits
exact, clearance by the margin along the motion), so the guarantees are those of the planner.
Planning backwards in time needs a static scene: with moving obstacles the bridge declines. The
generator's seed is fixed, so the same input gives the same result bit for bit.

The planner (:mod:`vofabrik.planning.planner`) imports this module; this module imports the
run (:mod:`vofabrik.planning.run`), never the planner.
"""

from __future__ import annotations

import enum
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vofabrik.planning.run import Run
from vofabrik.planning.settings import STALL_STEPS

#: Samples per connection segment for the tip's path length when cutting it into steps.
RETIME_SAMPLES = 64


class BridgeStatus(enum.Enum):
    """Outcome of :func:`plan_bridge`."""

    FOUND = "found"
    """A checked path from the stuck configuration to one with the tip at the goal."""
    MOVING_OBSTACLES = "moving_obstacles"
    """Declined: planning backwards in time needs a static scene."""
    NO_GOAL_CONFIGURATION = "no_goal_configuration"
    """No home (nor the zero configuration) leads the planner to the goal."""
    NO_CONNECTION = "no_connection"
    """The joint-space search did not connect within its budget."""


@dataclass(frozen=True)
class BridgeSettings:
    """Budgets of the bridge (deterministic: no wall-clock limit).

    Attributes:
        seed: Seed of the joint-space search's generator.
        step: Largest joint change of a tree edge [rad].
        iterations: Samples of the joint-space search.
        probe: Samples of a first, shorter search towards each point the backward plan
            retreats to, in turn; only when none of them connects does each get
            ``iterations``, in the same order (a point farther from the passage often
            connects at once where a nearer one takes the whole budget and fails).
        max_steps: Planner steps of each of the two sub-plans (to the goal, backwards).
    """

    seed: int = 0
    step: float = 0.12
    iterations: int = 10000
    probe: int = 1000
    max_steps: int = 400

    def budgets(self) -> tuple[int, ...]:
        """The joint-space search's samples per retreat point, round by round."""
        if 0 < self.probe < self.iterations:
            return (self.probe, self.iterations)
        return (self.iterations,)


@dataclass(frozen=True)
class BridgeResult:
    """What :func:`plan_bridge` found.

    Attributes:
        status: See :class:`BridgeStatus`.
        path: Configurations after the stuck one, one per planner step, ``(k, n)`` [rad]; the
            last has the tip at the goal. Empty unless ``status`` is ``FOUND``.
        clearances: Each step's checked clearance [m], ``(k,)``.
        checked: Configurations each step's motion check evaluated, ``(k,)``.
        reason: Why it failed, or ``""``.
        figures: Sizes of the parts (steps to the goal, backwards, connection nodes, ...).
    """

    status: BridgeStatus
    path: np.ndarray
    clearances: np.ndarray
    checked: np.ndarray
    reason: str = ""
    figures: tuple[tuple[str, float], ...] = ()

    def summary(self, compute_time: float) -> dict:
        """The figures as plain JSON values (for the trajectory's ``meta``)."""
        return {
            "status": self.status.value,
            "reason": self.reason,
            **{k: int(v) for k, v in self.figures},
            "compute_time": compute_time,
        }


def settings(value: object) -> BridgeSettings | None:
    """The bridge settings ``plan``'s ``fallback`` asks for: ``"bridge"`` or a
    :class:`BridgeSettings`; None for anything else (no fallback, or the tip-path RRT)."""
    if isinstance(value, BridgeSettings):
        return value
    if isinstance(value, str) and value == "bridge":
        return BridgeSettings()
    return None


def _failed(status: BridgeStatus, reason: str, n: int) -> BridgeResult:
    empty = np.empty((0, n))
    return BridgeResult(status, empty, np.empty(0), np.empty(0, dtype=np.int64), reason)


def walk(run: Run, q: np.ndarray, goal: np.ndarray, t: float, max_steps: int) -> list[np.ndarray]:
    """The planner's steps from ``q`` towards ``goal`` (static scene, time ``t``), until the tip
    is within the tolerance, the planner stalls as :func:`vofabrik.plan` would call it, or
    ``max_steps``; the configurations visited, ``q`` first."""
    path = [np.array(q, dtype=np.float64)]
    best, since = math.inf, 0
    for _ in range(max_steps):
        dist = float(np.linalg.norm(run.tip(path[-1]) - goal))
        if dist <= run.scene.tolerance:
            break
        if dist < best - 1e-3:
            best, since = dist, 0
        elif since >= STALL_STEPS:
            break
        out = run.step(path[-1], goal, t)
        if out is None:
            break
        path.append(out[0])
        since += 1
    # drop the held steps at the end of a stall: they repeat the last configuration
    while len(path) > 1 and np.array_equal(path[-1], path[-2]):
        path.pop()
    return path


def _seeds(run: Run) -> list[np.ndarray]:
    """The robot's homes by name, then the zero configuration, those clear in the scene."""
    from vofabrik.scene.scene import start_clearance

    robot = run.robot
    out: list[np.ndarray] = []
    for q in [robot.homes[k] for k in sorted(robot.homes)] + [np.zeros(robot.n_joints)]:
        q = np.asarray(q, dtype=np.float64)
        if not robot.within_limits(q) or any(np.array_equal(q, s) for s in out):
            continue
        if start_clearance(_with_start(run, q))[0] >= run.need:
            out.append(q)
    return out


def _with_start(run: Run, q: np.ndarray):
    from dataclasses import replace

    return replace(run.scene, start=q)


class _Tree:
    """A joint-space tree: nodes (rows of a growing array) and parents, grown by a fixed-length
    steer."""

    def __init__(self, root: np.ndarray) -> None:
        self._q = np.empty((64, root.shape[0]))
        self._q[0] = root
        self.size = 1
        self.parent = [-1]

    def node(self, i: int) -> np.ndarray:
        return self._q[i]

    def add(self, q: np.ndarray, parent: int) -> int:
        """Append ``q`` as a child of node ``parent``; its index."""
        if self.size == self._q.shape[0]:
            self._q = np.concatenate([self._q, np.empty_like(self._q)])
        self._q[self.size] = q
        self.parent.append(parent)
        self.size += 1
        return self.size - 1

    def nearest(self, q: np.ndarray) -> int:
        """The node closest to ``q`` in the largest joint difference (the first of ties)."""
        d = np.abs(self._q[: self.size] - q).max(axis=1)
        return int(np.argmin(d))

    def branch(self, i: int) -> list[np.ndarray]:
        out = []
        while i >= 0:
            out.append(self._q[i].copy())
            i = self.parent[i]
        return out


def _edge_ok(run: Run, a: np.ndarray, b: np.ndarray, t: float) -> bool:
    return run.motion(a, b, t, None)[0]


def _extend(run: Run, tree: _Tree, q: np.ndarray, step: float, t: float) -> tuple[int, bool]:
    """Grow ``tree`` one edge towards ``q``: (new node or -1, whether it is ``q``)."""
    i = tree.nearest(q)
    near = tree.node(i)
    d = q - near
    m = float(np.abs(d).max())
    new = q.copy() if m <= step else near + d * (step / m)
    if not _edge_ok(run, near, new, t):
        return -1, False
    return tree.add(new, i), m <= step


def connect(
    run: Run,
    a: np.ndarray,
    b: np.ndarray,
    t: float,
    settings: BridgeSettings,
    samples: int | None = None,
) -> list[np.ndarray] | None:
    """A joint-space path from ``a`` to ``b`` whose edges pass the motion check, or None.

    RRT-Connect with ``samples`` (default ``settings.iterations``) samples uniform within the
    joint limits (seeded: a search with fewer samples is the start of one with more), then a
    greedy shortcut.
    """
    robot = run.robot
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    rng = np.random.default_rng(settings.seed)
    ta, tb = _Tree(np.array(a, dtype=np.float64)), _Tree(np.array(b, dtype=np.float64))
    swapped = False
    path = None
    for _ in range(settings.iterations if samples is None else samples):
        k, _ = _extend(run, ta, rng.uniform(lo, hi), settings.step, t)
        if k >= 0:
            j, reached = -1, False
            while not reached:  # connect the other tree towards the new node
                j, reached = _extend(run, tb, ta.node(k), settings.step, t)
                if j < 0:
                    break
            if reached:
                first, second = (tb, ta) if swapped else (ta, tb)
                ka, kb = (j, k) if swapped else (k, j)
                path = first.branch(ka)[::-1] + second.branch(kb)[1:]
                break
        ta, tb, swapped = tb, ta, not swapped
    if path is None:
        return None
    return _shortcut(run, path, t)


def _shortcut(run: Run, path: list[np.ndarray], t: float) -> list[np.ndarray]:
    """From each kept node, jump to the farthest later node the motion check allows."""
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not _edge_ok(run, path[i], path[j], t):
            j -= 1
        out.append(path[j])
        i = j
    return out


def _retime(run: Run, path: list[np.ndarray]) -> list[np.ndarray]:
    """Cut ``path``'s straight joint segments into steps within each joint's change per step
    and the tip's step bound (measured between the steps' end configurations)."""
    out: list[np.ndarray] = []
    rate = run.rate
    for a, b in itertools.pairwise(path):
        d = b - a
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(rate > 0, np.abs(d) / rate, 0.0)
        fine = [run.tip(a + d * u) for u in np.linspace(0.0, 1.0, RETIME_SAMPLES + 1)]
        length = sum(float(np.linalg.norm(p1 - p0)) for p0, p1 in itertools.pairwise(fine))
        m = max(1, math.ceil(float(ratio.max())), math.ceil(length / (0.9 * run.tip_step)))
        while True:
            qs = [a + d * (s / m) for s in range(1, m + 1)]
            tips = [fine[0]] + [run.tip(q) for q in qs]
            if all(np.linalg.norm(p1 - p0) <= run.tip_step for p0, p1 in itertools.pairwise(tips)):
                break
            m += max(1, m // 8)
        out.extend(qs)
    return out


def _to_goal(run: Run, goal: np.ndarray, t: float, max_steps: int) -> list[np.ndarray] | None:
    """The walk from the first home whose walk ends with the tip at ``goal``; None: none does."""
    for s in _seeds(run):
        fwd = walk(run, s, goal, t, max_steps)
        if np.linalg.norm(run.tip(fwd[-1]) - goal) <= run.scene.tolerance:
            return fwd
    return None


def plan_bridge(
    run: Run,
    q: np.ndarray,
    goal: np.ndarray,
    t: float,
    retreat: Sequence[np.ndarray] = (),
    settings: BridgeSettings | None = None,
) -> BridgeResult:
    """From the stuck configuration ``q`` at time ``t`` to one with the tip at ``goal``.

    Args:
        run: The planner's run state (its scene, checks and steps).
        q: Where the planner is blocked, ``(n,)`` [rad].
        goal: The goal the planner could not reach, ``(3,)`` [m].
        t: The time of ``q`` [s].
        retreat: Tip positions ``(3,)`` [m] the backward plan goes on to, in turn, when the
            stuck configuration does not connect to where it pulled the tip (the planner passes
            the goals reached before, latest first, then the start's tip).
        settings: Budgets and the seed.

    Returns:
        A :class:`BridgeResult`; algorithmic failures are its status, never an exception.
    """
    settings = settings or BridgeSettings()
    n = run.robot.n_joints
    if len(run.arr.moving):
        return _failed(BridgeStatus.MOVING_OBSTACLES, "the scene has moving obstacles", n)
    # 1. a configuration with the tip at the goal, planned from a home
    fwd = _to_goal(run, goal, t, settings.max_steps)
    if fwd is None:
        return _failed(BridgeStatus.NO_GOAL_CONFIGURATION, "no home leads to the goal", n)
    there = fwd[-1]
    # 2. backwards from there towards the stuck tip, then on towards each of ``retreat``,
    # keeping the slack spread; 3. after each, try to connect the stuck configuration to the
    # end of the backward plan through joint space (farther from the passage is easier): a
    # short search at each in turn first, then the full one (BridgeSettings.probe)
    back_run = Run(run.scene, run.res, relieve=True)
    back = [there]
    ends: list[int] = []  # where the backward plan reached each retreat point: back[:end]
    targets = [run.tip(q), *retreat]
    link, end = None, 0
    for samples in settings.budgets():
        for k, target in enumerate(targets):
            if k == len(ends):
                point = np.asarray(target, float)
                back += walk(back_run, back[-1], point, t, settings.max_steps)[1:]
                ends.append(len(back))
            end = ends[k]
            link = connect(run, q, back[end - 1], t, settings, samples)
            if link is not None:
                break
        if link is not None:
            break
    if link is None:
        return _failed(BridgeStatus.NO_CONNECTION, "the joint-space search did not connect", n)
    back = back[:end]
    steps = _retime(run, link) + back[::-1][1:]
    # 4. every step checked again, at its own time
    clear, checked = [], []
    prev = np.array(q, dtype=np.float64)
    for k, q_next in enumerate(steps):
        ok, d, c = run.motion(prev, q_next, t + k * run.ts, None)
        if not ok or not run.robot.within_limits(q_next):
            return _failed(BridgeStatus.NO_CONNECTION, f"step {k + 1} failed its check", n)
        clear.append(d)
        checked.append(c)
        prev = q_next
    figures = (
        ("steps_to_goal", float(len(fwd) - 1)),
        ("steps_backwards", float(len(back) - 1)),
        ("connection_nodes", float(len(link))),
        ("steps", float(len(steps))),
    )
    return BridgeResult(
        BridgeStatus.FOUND,
        np.array(steps),
        np.array(clear),
        np.array(checked, dtype=np.int64),
        "",
        figures,
    )

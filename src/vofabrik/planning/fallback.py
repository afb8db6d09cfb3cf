"""A global tip path for when the local planner is blocked: a seeded RRT-Connect over tip positions.

The planner's tip velocity obstacle is local: in a concave pocket (a goal behind a cup-shaped
wall) every admissible tip velocity leads back into the pocket and the goal ends ``blocked``.
:func:`plan_tip_path` searches the whole workspace instead: two rapidly-exploring random trees
(RRT-Connect, Kuffner & LaValle 2000) of tip positions, one from the current tip and one from the
goal, grown with a seeded generator, so the same input gives the same path bit for bit.

* Every tree edge keeps the tip's sphere clear of every obstacle sphere (where they are at the
  time of the query) by the tip's radius, the margin and the planner's berth (half the longest
  link); near the start and the goal, no closer than they are themselves.
* Once the trees meet, the path is shortcut (greedily, from each end in turn, over its points
  at most ``step`` apart) and cut into waypoints at most ``step`` apart. Each waypoint is then
  checked by the scene-aware IK (:func:`vofabrik.solve_ik_batch` with the scene: VO-FABRIK
  against the obstacles and the arm itself), in a chain from the arm's configuration, each seeded
  by the previous one's: a configuration clear by the margin must put the tip there. A path the IK
  refuses is tried unshortcut; if that fails too, the first refused waypoint is banned and the
  trees grow again.

:class:`Detour` hands the waypoints to the planner one by one; the planner reaches each with its
normal VO-FABRIK steps, so every configuration it outputs keeps every guarantee (limits, speed
limits, clearance along the motion): the tree only says where the tip should go.

The tip space and its trees are in :mod:`vofabrik.planning.tip_space`. Imports: this module uses
:mod:`vofabrik.ik.batch` and is used by :mod:`vofabrik.planning.planner`.
"""

from __future__ import annotations

import dataclasses
import enum
import time
from dataclasses import dataclass, field

import numpy as np

from vofabrik.errors import InvalidInputError
from vofabrik.ik.batch import CONVERGED, solve_ik_batch
from vofabrik.planning.tip_space import (
    TipObstacles,
    TipSpace,
    TipTree,
    dense_path,
    smooth,
    tip_obstacles,
)
from vofabrik.scene.scene import Scene, SphereSet

#: Names accepted for the fallback in a scene file (``fallback:``) and by ``plan``.
METHODS = ("rrt", "bridge")


class TipPathStatus(enum.Enum):
    """Outcome of :func:`plan_tip_path`."""

    FOUND = "found"
    """A clear tip path from the start to the goal, every waypoint checked by the IK."""
    NO_PATH = "no_path"
    """None within the budget (or the start or goal is not clear); ``reason`` says which."""


@dataclass(frozen=True)
class RRT:
    """Settings of the tip-path search (all deterministic budgets; no wall-clock limit).

    Attributes:
        seed: Seed of the generator that samples tip positions.
        step: Longest tree edge and waypoint spacing [m].
        max_nodes: Most tree nodes (the start included).
        max_samples: Most samples drawn.
        goal_bias: Fraction of samples that are the goal itself.
        berth: Extra clearance of the tip path beyond the tip's radius and the margin [m]
            (default ``None``: half the longest link, as the planner's tip VO keeps).
        tries: Most tip paths planned per goal (each from where the previous one stalled).
        restarts: Most searches per tip path: a waypoint the IK refuses is banned and the trees
            grow again.
        waypoint_tolerance: A waypoint counts as passed when the tip is this close [m].
    """

    seed: int = 0
    step: float = 0.1
    max_nodes: int = 600
    max_samples: int = 6000
    goal_bias: float = 0.15
    berth: float | None = None
    tries: int = 3
    restarts: int = 3
    waypoint_tolerance: float = 0.02

    def __post_init__(self) -> None:
        for name in ("step", "waypoint_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise InvalidInputError(f"fallback.{name}", v, "must be a positive number [m]")
        for name in ("max_nodes", "max_samples", "tries", "restarts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidInputError(f"fallback.{name}", v, "must be a positive integer")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InvalidInputError("fallback.seed", self.seed, "must be an integer >= 0")
        if not (isinstance(self.goal_bias, (int, float)) and 0.0 <= self.goal_bias <= 1.0):
            raise InvalidInputError("fallback.goal_bias", self.goal_bias, "must be in [0, 1]")
        b = self.berth
        if b is not None and not (isinstance(b, (int, float)) and np.isfinite(b) and b >= 0):
            raise InvalidInputError("fallback.berth", b, "must be a number >= 0 [m] or None")


@dataclass(frozen=True, eq=False)
class TipPath:
    """Result of :func:`plan_tip_path`.

    Attributes:
        status: See :class:`TipPathStatus`.
        waypoints: Tip positions after the start, the goal last [m], ``(k, 3)`` (``k = 0`` when
            no path was found).
        configurations: The IK's configuration for each waypoint [rad], ``(k, n)``.
        reason: Why no path was found (empty when found).
        nodes: Tree nodes grown.
        samples: Samples drawn.
        length: Length of the tip path from the start [m] (``inf`` when none).
        compute_time: Wall time of the search [s] (the only field that varies between runs).
    """

    status: TipPathStatus
    waypoints: np.ndarray
    configurations: np.ndarray
    reason: str = ""
    nodes: int = 0
    samples: int = 0
    length: float = float("inf")
    compute_time: float = 0.0

    @property
    def found(self) -> bool:
        return self.status is TipPathStatus.FOUND

    def summary(self) -> dict:
        """The figures as plain JSON values (for the trajectory's ``meta``)."""
        return {
            "status": self.status.value,
            "reason": self.reason,
            "nodes": self.nodes,
            "samples": self.samples,
            "waypoints": len(self.waypoints),
            "length": float(self.length) if np.isfinite(self.length) else None,
            "compute_time": self.compute_time,
        }


def settings(value: object) -> RRT | None:
    """The fallback settings ``plan`` uses for ``value`` (True, "rrt", an :class:`RRT`; None)."""
    if value is None or value is False or value == "none":
        return None
    if value is True or value == "rrt":
        return RRT()
    if isinstance(value, RRT):
        return value
    raise InvalidInputError(
        "fallback",
        value,
        f"expected True, False, one of {', '.join(METHODS)}, an RRT or a BridgeSettings",
    )


def _scene_with(scene: Scene, obs: TipObstacles) -> Scene:
    """The scene with exactly ``obs``' spheres as its (static) obstacles, for the IK."""
    out = dataclasses.replace(scene, obstacles=())
    k = len(obs.radii)
    # Scene.spheres is a cached property: seed its cache with the given spheres
    out.__dict__["spheres"] = SphereSet(
        obs.centers, obs.radii, np.zeros((k, 3)), np.full(k, -1, dtype=np.int64)
    )
    return out


def _ik(scene: Scene, point: np.ndarray, seed_q: np.ndarray) -> np.ndarray | None:
    """A configuration clear by the margin with its tip at ``point``, seeded by ``seed_q``."""
    try:
        r = solve_ik_batch(scene.robot, point[None, :], seed_q, scene=scene, tol=scene.tolerance)
    except InvalidInputError:  # the seed is not clear at time 0 (a moving obstacle)
        return None
    if int(r.status[0]) != CONVERGED or not float(r.clearance[0]) >= scene.margin:
        return None
    return np.array(r.q[0])


def _chain(scene: Scene, points: np.ndarray, q: np.ndarray) -> np.ndarray | None:
    """IK configurations for ``points`` in turn, each seeded by the previous one; None: fails."""
    out = []
    for p in points:
        q_next = _ik(scene, p, q)
        if q_next is None:
            return None
        out.append(q_next)
        q = q_next
    return np.array(out).reshape(len(points), len(q))


def _no_path(reason: str, t0: float, nodes: int = 0, samples: int = 0, n: int = 0) -> TipPath:
    return TipPath(
        TipPathStatus.NO_PATH,
        np.zeros((0, 3)),
        np.zeros((0, n)),
        reason,
        nodes,
        samples,
        float("inf"),
        time.perf_counter() - t0,
    )


def _connect(space: TipSpace, a: TipTree, b: TipTree, rrt: RRT, rng: np.random.Generator):
    """Grow ``a`` and ``b`` towards each other (RRT-Connect); the joining nodes or None."""
    base, reach = space.base, space.reach
    samples = 0
    while samples < rrt.max_samples and a.count + b.count < rrt.max_nodes:
        samples += 1
        if rng.random() < rrt.goal_bias:
            sample = b.pts[0]
        else:
            sample = base + rng.uniform(-reach, reach, 3)
            if not space.point_ok(sample) or space.obs.clearance(sample) < space.full:
                a, b = b, a
                continue
        k = space.extend(a, a.nearest(sample), sample, rrt.step)
        if k is not None:
            # connect: step b towards a's new node until blocked or there
            target = a.pts[k]
            j = b.nearest(target)
            while True:
                if float(np.linalg.norm(b.pts[j] - target)) <= 1e-12:
                    return a, k, b, j, samples
                nxt = space.extend(b, j, target, rrt.step)
                if nxt is None:
                    break
                j = nxt
        a, b = b, a
    return None, -1, None, -1, samples


def plan_tip_path(
    scene: Scene,
    q: object,
    goal: object,
    *,
    t: float = 0.0,
    rrt: RRT | None = None,
    spheres: tuple[np.ndarray, np.ndarray] | None = None,
) -> TipPath:
    """A tip path from the tip at ``q`` to ``goal`` around the scene's obstacles (RRT-Connect).

    The two trees (from the tip and from the goal) grow in the free tip space; once they meet,
    the path is shortcut, cut into waypoints at most ``rrt.step`` apart and checked by the IK in
    a chain from ``q``. A waypoint the IK refuses is banned (the trees avoid a ball of
    ``rrt.step`` around it) and the search starts again, at most ``rrt.restarts`` times.

    Args:
        scene: The scene (its obstacles, margin, tolerance and robot).
        q: The arm's configuration [rad], ``(n,)``; the path starts at its tip.
        goal: The tip goal [m], ``(3,)``.
        t: Time of the query [s]: moving obstacles are taken where they are then.
        rrt: The settings (default :class:`RRT()`).
        spheres: The obstacle spheres where they are at ``t`` (centres [m] ``(m, 3)``, radii
            [m] ``(m,)``) instead of the scene's covers, e.g. with sensed spheres added (the
            planner passes its own when a sensor feeds it); the IK then works with these too.

    Returns:
        A :class:`TipPath`; when none is found its status is ``no_path`` with the reason (never
        an exception for an algorithmic outcome).

    Raises:
        InvalidInputError: a malformed ``q`` or ``goal``.
    """
    t0 = time.perf_counter()
    rrt = rrt or RRT()
    robot = scene.robot
    q0 = robot.validate_q(q, "q")
    goal_p = np.asarray(goal, dtype=np.float64)
    if goal_p.shape != (3,) or not np.all(np.isfinite(goal_p)):
        raise InvalidInputError("goal", goal, "expected 3 finite numbers [m]")
    n = robot.n_joints
    obs = tip_obstacles(scene, t, rrt.berth, spheres)
    ik_scene = scene if spheres is None else _scene_with(scene, obs)
    start = robot.tip(q0)
    base = np.array(robot.origins[0, :3, 3])
    space = TipSpace(obs, base, float(robot.reach))
    space.ban_radius = rrt.step
    if float(np.linalg.norm(goal_p - base)) > space.reach:
        return _no_path("the goal is beyond the arm's reach", t0, n=n)
    c_start, c_goal = obs.clearance(start), obs.clearance(goal_p)
    if c_goal < obs.hard:
        return _no_path("the goal is not clear for the tip", t0, n=n)
    rng = np.random.default_rng(rrt.seed)
    nodes = samples = 0
    reason = ""
    # with the berth first; then without it, for openings narrower than the berth
    for berth in dict.fromkeys((obs.berth, 0.0)):
        space.full = obs.hard + berth
        for _ in range(rrt.restarts):
            ta = TipTree(start, c_start, rrt.max_nodes)
            tb = TipTree(goal_p, c_goal, rrt.max_nodes)
            a, ka, b, kb, used = _connect(space, ta, tb, rrt, rng)
            nodes += ta.count + tb.count
            samples += used
            if a is None or b is None:
                reason = f"no clear tip path found ({nodes} nodes, {samples} samples)"
                break
            path = _joined(a, ka, b, kb, tb)
            found = _followed(ik_scene, space, path, start, q0, rrt.step)
            if found is not None:
                pts, confs, length = found
                took = time.perf_counter() - t0
                return TipPath(TipPathStatus.FOUND, pts, confs, "", nodes, samples, length, took)
            bad = _first_refused(ik_scene, dense_path(path, rrt.step), q0)
            space.banned.append(bad)
            reason = (
                f"the IK refused the tip path at {np.round(bad, 3).tolist()} "
                f"({nodes} nodes, {samples} samples, {len(space.banned)} tries)"
            )
    return _no_path(reason, t0, nodes, samples, n)


def _joined(a: TipTree, ka: int, b: TipTree, kb: int, tb: TipTree) -> np.ndarray:
    """The tip path through the two trees' branches that met (``ka`` in ``a``, ``kb`` in
    ``b``), from the start's tree to the goal's (``tb``)."""
    ends = (a.branch(ka)[::-1], b.branch(kb))
    if a is tb:
        ends = (b.branch(kb)[::-1], a.branch(ka))
    return np.array(ends[0] + ends[1][1:])


def _followed(
    ik_scene: Scene,
    space: TipSpace,
    path: np.ndarray,
    start: np.ndarray,
    q0: np.ndarray,
    step: float,
) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The path shortcut (else only cut into waypoints ``step`` apart) that the IK follows in a
    chain from ``q0``: its waypoints, configurations and length [m]; None when it refuses both."""
    for pts in (smooth(space, path, step), dense_path(path, step)):
        confs = _chain(ik_scene, pts, q0)
        if confs is not None:
            lengths = np.linalg.norm(np.diff(np.vstack([start, pts]), axis=0), axis=1)
            return pts, confs, float(np.sum(lengths))
    return None


def _first_refused(scene: Scene, points: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The first of ``points`` the IK chain from ``q`` refuses (the last one if none)."""
    for p in points:
        q_next = _ik(scene, p, q)
        if q_next is None:
            return p
        q = q_next
    return points[-1]


@dataclass
class Detour:
    """The planner's progress along a tip path: the waypoint it heads for, and what is left.

    Attributes:
        path: The tip path (found).
        tolerance: A waypoint is passed when the tip is this close [m].
        index: The waypoint the tip heads for.
    """

    path: TipPath
    tolerance: float
    index: int = 0
    _tail: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        w = self.path.waypoints
        seg = np.linalg.norm(np.diff(w, axis=0), axis=1)
        # _tail[i]: path length from waypoint i to the goal [m]
        self._tail = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])

    def target(self, tip: np.ndarray) -> np.ndarray:
        """The waypoint to head for from ``tip`` (passing those within the tolerance)."""
        w = self.path.waypoints
        while self.index < len(w) - 1 and np.linalg.norm(w[self.index] - tip) <= self.tolerance:
            self.index += 1
        return w[self.index]

    def remaining(self, tip: np.ndarray) -> float:
        """Length of the rest of the path from ``tip`` [m] (the progress measure)."""
        w = self.path.waypoints
        return float(np.linalg.norm(w[self.index] - tip) + self._tail[self.index])

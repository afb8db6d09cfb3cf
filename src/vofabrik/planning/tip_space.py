"""The free tip space of the tip-path fallback (:mod:`vofabrik.planning.fallback`): the obstacle
spheres the tip keeps clear of, the trees of tip positions, and the shortcut path through them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vofabrik.robot.collision_model import CollisionModel
from vofabrik.scene.scene import Scene

#: Extra clearance of the tip path, as a fraction of the longest link (as the planner's berth).
BERTH = 0.5


@dataclass(frozen=True, eq=False)
class TipObstacles:
    """The obstacle spheres the tip keeps clear of, where they are at the time of the query."""

    centers: np.ndarray
    radii: np.ndarray
    hard: float  # the tip's radius + the margin [m]
    berth: float  # extra clearance preferred along the path [m]

    def clearance(self, p: np.ndarray) -> float:
        """Distance from the point ``p`` to the nearest sphere's surface [m] (inf: none)."""
        if len(self.radii) == 0:
            return float("inf")
        return float(np.min(np.linalg.norm(self.centers - p, axis=1) - self.radii))

    def segment_clearance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Distance from the segment ``a``-``b`` to the nearest sphere's surface [m]."""
        if len(self.radii) == 0:
            return float("inf")
        d = b - a
        dd = float(d @ d)
        s = np.zeros(len(self.radii)) if dd == 0 else np.clip((self.centers - a) @ d / dd, 0, 1)
        closest = a + s[:, None] * d
        return float(np.min(np.linalg.norm(self.centers - closest, axis=1) - self.radii))


def tip_obstacles(
    scene: Scene, t: float, berth: float | None, spheres: tuple[np.ndarray, np.ndarray] | None
) -> TipObstacles:
    """The scene's spheres at ``t`` (or ``spheres``), with the tip's radius plus the margin and
    the berth (default :data:`BERTH` of the longest link)."""
    cm = CollisionModel.from_robot(scene.robot)
    if berth is None:
        berth = BERTH * float(np.max(cm.extent - cm.link_radius))
    if spheres is None:
        s = scene.spheres
        centers, radii = s.centers + t * s.velocities, s.radii
    else:
        centers, radii = spheres
    return TipObstacles(
        np.ascontiguousarray(centers, dtype=np.float64).reshape(-1, 3),
        np.ascontiguousarray(radii, dtype=np.float64).reshape(-1),
        float(cm.tip_radius + scene.margin),
        float(berth),
    )


def densify(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    """Points after ``a`` up to ``b`` (included), at most ``step`` apart, ``(k, 3)``."""
    k = max(1, int(np.ceil(float(np.linalg.norm(b - a)) / step - 1e-9)))
    s = np.arange(1, k + 1)[:, None] / k
    return a + s * (b - a)


class TipTree:
    """Tip positions grown from a root, with each node's clearance and parent."""

    def __init__(self, root: np.ndarray, clearance: float, size: int):
        self.pts = np.empty((size, 3))
        self.clear = np.empty(size)
        self.parent = np.full(size, -1, dtype=np.int64)
        self.pts[0], self.clear[0] = root, clearance
        self.count = 1

    def nearest(self, p: np.ndarray) -> int:
        return int(np.argmin(np.sum((self.pts[: self.count] - p) ** 2, axis=1)))

    def add(self, p: np.ndarray, clearance: float, parent: int) -> int:
        k = self.count
        self.pts[k], self.clear[k], self.parent[k] = p, clearance, parent
        self.count += 1
        return k

    def branch(self, k: int) -> list[np.ndarray]:
        """Positions from node ``k`` back to the root."""
        out = [self.pts[k]]
        while self.parent[k] >= 0:
            k = int(self.parent[k])
            out.append(self.pts[k])
        return out


class TipSpace:
    """The free tip space: the arm's reach, the inflated spheres, the IK's refusals."""

    def __init__(self, obs: TipObstacles, base: np.ndarray, reach: float):
        self.obs = obs
        self.base = base
        self.reach = reach
        self.full = obs.hard + obs.berth
        self.banned: list[np.ndarray] = []  # tip positions the IK refused
        self.ban_radius = 0.0

    def point_ok(self, p: np.ndarray) -> bool:
        if float(np.linalg.norm(p - self.base)) > self.reach:
            return False
        return all(float(np.linalg.norm(p - b)) > self.ban_radius for b in self.banned)

    def need(self, c_from: float) -> float:
        """Clearance a segment needs when it leaves a point of clearance ``c_from`` [m]."""
        return min(self.full, max(self.obs.hard, c_from))

    def extend(self, tree: TipTree, k: int, toward: np.ndarray, step: float) -> int | None:
        """One edge from node ``k`` towards ``toward`` (at most ``step``); the new node or None."""
        a = tree.pts[k]
        d = float(np.linalg.norm(toward - a))
        if d < 1e-9:
            return None
        b = toward if d <= step else a + (toward - a) * (step / d)
        if not self.point_ok(b):
            return None
        if self.obs.segment_clearance(a, b) < self.need(float(tree.clear[k])):
            return None
        if len(tree.pts) == tree.count:
            return None
        return tree.add(b, self.obs.clearance(b), k)

    def segment_ok(self, a: np.ndarray, b: np.ndarray, ca: float, cb: float) -> bool:
        if self.banned:
            for p in densify(a, b, self.ban_radius):
                if not self.point_ok(p):
                    return False
        return self.obs.segment_clearance(a, b) >= self.need(min(ca, cb))


def dense_path(path: np.ndarray, step: float) -> np.ndarray:
    """The path's points after its first, at most ``step`` apart, ``(k, 3)``."""
    return np.vstack([densify(path[i], path[i + 1], step) for i in range(len(path) - 1)])


def _shortcut(space: TipSpace, path: np.ndarray) -> np.ndarray:
    """Greedy shortcuts of the path: from each kept point, the farthest a clear segment reaches."""
    clear = np.array([space.obs.clearance(p) for p in path])
    last = len(path) - 1
    keep = [0]
    i = 0
    while i < last:
        j = last
        while j > i + 1 and not space.segment_ok(path[i], path[j], clear[i], clear[j]):
            j -= 1
        keep.append(j)
        i = j
    return path[keep]


def smooth(space: TipSpace, path: np.ndarray, step: float) -> np.ndarray:
    """Shortcuts forwards, then backwards, over the densified path; waypoints after the start."""
    for _ in range(2):
        dense = np.vstack([path[:1], dense_path(path, step)])
        path = _shortcut(space, dense[::-1])  # reversed: each pass starts from the other end
    return dense_path(path, step)

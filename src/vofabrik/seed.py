"""Breaking the symmetry of a straight chain asked to shorten along its own line.

When every node of the chain lies on the line from its first joint to its tip and the target lies
on that line too, closer, FABRIK's passes keep the chain straight: each node is asked to move
along the line, which no single joint can do, so nothing moves (Jacobian solvers stall there too).
The planner then starts the IK from a bent seed: three joints near the base whose axes are
parallel to each other and perpendicular to the line turn by ``+ε, -2ε, +ε``, a small hump that
leaves the rest of the chain parallel to the line. From there FABRIK can grow the hump. The choice
is deterministic; it needs no knowledge of the scene.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik.robot.model import Robot

#: Angle of the seed's hump [rad].
EPSILON = 0.05
#: Joints considered for the hump: the first part of the chain.
HUMP_PART = 0.5


def is_straight_retraction(points: np.ndarray, target: np.ndarray) -> bool:
    """Whether ``points`` ``(n + 1, 3)`` lie on one line with ``target`` on it, inside the tip."""
    line = straight_line(points)
    return line is not None and target_on_line(line, target)


def straight_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float] | None:
    """``(base, unit direction, length)`` when ``points`` ``(n + 1, 3)`` lie on one line."""
    ok, base, u, length = _straight_line(np.ascontiguousarray(points, dtype=np.float64))
    return (base, u, length) if ok else None


@njit(cache=True)
def _straight_line(points: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray, float]:
    """:func:`straight_line`, compiled: ``(on one line, base, unit direction, length)``."""
    m = points.shape[0]
    base = points[0].copy()
    line = points[m - 1] - base
    length = np.sqrt(line[0] * line[0] + line[1] * line[1] + line[2] * line[2])
    if length < 1e-9:
        return False, base, line, length
    u = line / length
    # the middle node clearly off the line settles it cheaply (twice the tolerance: rounding
    # cannot make the full test below disagree)
    w = points[m // 2] - base
    wu = w[0] * u[0] + w[1] * u[1] + w[2] * u[2]
    off2 = 0.0
    for r in range(3):
        off2 += (w[r] - wu * u[r]) ** 2
    if off2 > (2e-6 * length) ** 2:
        return False, base, u, length
    tol = 1e-6 * length
    for k in range(m):
        e0, e1, e2 = points[k, 0] - base[0], points[k, 1] - base[1], points[k, 2] - base[2]
        h = e0 * u[0] + e1 * u[1] + e2 * u[2]
        o0, o1, o2 = e0 - h * u[0], e1 - h * u[1], e2 - h * u[2]
        if np.sqrt(o0 * o0 + o1 * o1 + o2 * o2) > tol:
            return False, base, u, length
    return True, base, u, length


def target_on_line(line: tuple[np.ndarray, np.ndarray, float], target: np.ndarray) -> bool:
    """Whether ``target`` lies on a :func:`straight_line`, closer to its base than its tip."""
    base, u, length = line
    t = target - base
    t_off = t - (t @ u) * u
    return bool(np.linalg.norm(t_off) <= 1e-3 * length and t @ u < length)


def straight_seed(robot: Robot, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The bent seed for a straight chain at ``q``, inside ``[lo, hi]`` (``q`` if none fits)."""
    f = robot.frames(q)
    pts = robot.forward_kinematics(q)
    u = pts[-1] - pts[0]
    u /= np.linalg.norm(u)
    n = robot.n_joints
    world_axes = [f[j + 1, :3, :3] @ robot.axes[j] for j in range(n)]
    part = max(3, int(np.ceil(HUMP_PART * n)))
    candidates = [j for j in range(min(part, n)) if abs(world_axes[j] @ u) < 1e-6]
    for j1 in candidates:
        group = [k for k in candidates if k > j1 and abs(world_axes[k] @ world_axes[j1]) > 1 - 1e-9]
        if len(group) < 2:
            continue
        j2, j3 = group[0], group[1]
        seed = np.array(q, dtype=np.float64)
        for j, s in ((j1, 1.0), (j2, -2.0), (j3, 1.0)):
            seed[j] += s * EPSILON * float(world_axes[j] @ world_axes[j1])
        if np.all(seed >= lo) and np.all(seed <= hi):
            return seed
    return np.array(q, dtype=np.float64)

"""Where a step's IK starts: the bent seed of a straight chain, and the warm start's predictions.

When every node of the chain lies on the line from its first joint to its tip and the target lies
on that line too, closer, FABRIK's passes keep the chain straight: each node is asked to move
along the line, which no single joint can do, so nothing moves (Jacobian solvers stall there too).
The planner then starts the IK from a bent seed: three joints near the base whose axes are
parallel to each other and perpendicular to the line turn by ``+ε, -2ε, +ε``, a hump that leaves
the rest of the chain parallel to the line, sized to the step's shortening where the step's range
allows (:func:`hump_angle`). From there FABRIK can grow the hump.

Once the arm moves, the planner may start a step's IK from a prediction instead of the step's
start (:meth:`vofabrik.planning.run.Run.warm_start`): while the chain retracts along the line it
was straight on, its bend scaled to the step's shortening (:func:`scaled_bend`), or, if switched
on, the last step's motion repeated (:func:`extrapolated`). Every choice here is deterministic
and needs no knowledge of the scene; none changes what the IK's forward passes admit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.robot.kinematics import frames_into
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
    ok, base, u, length = straight_line_fit(np.ascontiguousarray(points, dtype=np.float64))
    return (base, u, length) if ok else None


@njit(cache=True)
def straight_line_fit(points: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray, float]:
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


def shortening(line: tuple[np.ndarray, np.ndarray, float], target: np.ndarray) -> float:
    """How much closer to the base of a :func:`straight_line` ``target`` lies than its tip [m]."""
    base, u, length = line
    return float(length - (target - base) @ u)


def straight_seed(
    robot: Robot,
    q: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    shortening: float | None = None,
) -> np.ndarray:
    """The bent seed for a straight chain at ``q``, inside ``[lo, hi]`` (``q`` if none fits).

    ``shortening`` [m]: how much closer to its base the tip should come. Given, the hump's angle
    is sized to it (:func:`hump_angle`), at most what ``[lo, hi]`` allows; otherwise it is
    :data:`EPSILON`.
    """
    f = robot.frames(q)
    pts = robot.forward_kinematics(q)
    u = pts[-1] - pts[0]
    u /= np.linalg.norm(u)
    n = robot.n_joints
    world_axes = [f[j + 1, :3, :3] @ robot.axes[j] for j in range(n)]
    part = max(3, int(np.ceil(HUMP_PART * n)))
    candidates = [j for j in range(min(part, n)) if abs(world_axes[j] @ u) < 1e-6]
    best: np.ndarray | None = None
    best_eps = 0.0
    for j1 in candidates:
        group = [k for k in candidates if k > j1 and abs(world_axes[k] @ world_axes[j1]) > 1 - 1e-9]
        if len(group) < 2:
            continue
        j2, j3 = group[0], group[1]
        joints = (j1, j2, j3)
        coef = np.array([s * float(world_axes[j] @ world_axes[j1]) for j, s in zip(joints, HUMP)])
        if shortening is None:
            eps = EPSILON
        else:
            span = float((pts[j3] - pts[j1]) @ u)
            eps = min(hump_angle(shortening, span), _room(q, lo, hi, joints, coef))
        seed = np.array(q, dtype=np.float64)
        seed[list(joints)] += eps * coef
        seed = np.minimum(np.maximum(seed, lo), hi)  # rounding at the room's edge
        if np.all(seed >= lo) and np.all(seed <= hi) and eps > best_eps:
            best, best_eps = seed, eps
            if shortening is None or eps >= hump_angle(shortening, span):
                break
    return best if best is not None else np.array(q, dtype=np.float64)


#: The hump's turns on its three joints, in units of its angle.
HUMP = (1.0, -2.0, 1.0)


def hump_angle(shortening: float, span: float) -> float:
    """The hump angle ``ε`` [rad] that brings the tip ``shortening`` [m] closer to the base.

    The three joints at ``x1 < x2 < x3`` along the line (``span = x3 - x1`` [m]) turn by
    ``+ε, -2ε, +ε``: the links between them lean by ``±ε`` and the chain after ``x3`` stays
    parallel to the line, ``span (1 - cos ε)`` closer to the base (on the line when ``x2`` is
    midway; otherwise ``|x3 + x1 - 2 x2| sin ε`` off it). Capped at π/2 (the largest shortening a
    hump gives is ``span``).
    """
    if span <= 0.0 or shortening <= 0.0:
        return 0.0
    return float(np.arccos(max(0.0, 1.0 - shortening / span)))


def _room(
    q: np.ndarray, lo: np.ndarray, hi: np.ndarray, joints: tuple[int, ...], coef: np.ndarray
) -> float:
    """The largest ``ε ≥ 0`` with ``q[joints] + ε coef`` inside ``[lo, hi]``."""
    room = np.inf
    for j, c in zip(joints, coef):
        if c > 0.0:
            room = min(room, (hi[j] - q[j]) / c)
        elif c < 0.0:
            room = min(room, (lo[j] - q[j]) / c)
    return max(0.0, float(room))


@njit(cache=True)
def relaxed(q: np.ndarray, lo: np.ndarray, hi: np.ndarray, relax: float) -> np.ndarray:
    """``q`` ``(n,)`` [rad] relaxed towards the straight chain: joint ``j`` scaled by
    ``1 - |relax| (j + 1) / n`` (ramped towards the tip) when ``relax > 0``, by
    ``1 - |relax| (n - j) / n`` (towards the base) when negative, clipped to ``[lo, hi]``: the
    seed of the planner's relaxed IK variants (:data:`vofabrik.planning.settings.VARIANTS`)."""
    n = q.shape[0]
    out = np.empty(n)
    a = abs(relax)
    for j in range(n):
        ramp = (j + 1) / n if relax > 0.0 else (n - j) / n
        out[j] = min(max(q[j] * (1.0 - a * ramp), lo[j]), hi[j])
    return out


@njit(cache=True)
def extrapolated(q_prev: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The last step's motion ``q_prev → q`` repeated: ``q + (q - q_prev)`` clipped to the step's
    range ``[lo, hi]`` (all ``(n,)`` [rad])."""
    out = np.empty(q.shape[0])
    for j in range(q.shape[0]):
        out[j] = min(max(2.0 * q[j] - q_prev[j], lo[j]), hi[j])
    return out


@njit(cache=True)
def scaled_bend(
    q_line: np.ndarray,
    base: np.ndarray,
    u: np.ndarray,
    length: float,
    q: np.ndarray,
    tip: np.ndarray,
    target: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray:
    """The bend of a chain retracting along a line, scaled to the step's shortening.

    ``q_line``: a configuration at which the chain was straight along the line from ``base``
    [m] along the unit ``u``, ``length`` [m] long (a :func:`straight_line`); ``q`` (tip at
    ``tip``) is bent from it. For small angles a bend ``q_line + λ (q - q_line)`` shortens the
    chain along the line ``λ²`` times as much (every link's lean scales by ``λ``, its shortening
    ``L (1 - cos φ)`` by ``λ²``), so ``λ = sqrt(s_target / s_now)`` with the shortenings of
    ``target`` and ``tip`` (:func:`shortening`). Clipped to ``[lo, hi]``. Empty when the chain
    is not shortened yet or the target is not closer than the line's end.
    """
    s_now = length - _dot_from(tip, base, u)
    s_target = length - _dot_from(target, base, u)
    if s_now <= 1e-9 * length or s_target <= 0.0:
        return np.empty(0)
    lam = np.sqrt(s_target / s_now)
    out = np.empty(q.shape[0])
    for j in range(q.shape[0]):
        out[j] = min(max(q_line[j] + lam * (q[j] - q_line[j]), lo[j]), hi[j])
    return out


@njit(cache=True, inline="always")
def _dot_from(x: np.ndarray, base: np.ndarray, u: np.ndarray) -> float:
    """``(x - base) · u``."""
    return (x[0] - base[0]) * u[0] + (x[1] - base[1]) * u[1] + (x[2] - base[2]) * u[2]


@kernel
def on_line(base: np.ndarray, u: np.ndarray, length: float, target: np.ndarray) -> bool:
    """:func:`target_on_line` of the line (``base``, unit ``u``, ``length``), compiled."""
    along = _dot_from(target, base, u)
    off = 0.0
    for r in range(3):
        d = target[r] - base[r] - along * u[r]
        off += d * d
    return np.sqrt(off) <= 1e-3 * length and along < length


@njit(cache=True)
def warm_guess(
    origins: np.ndarray,
    axes: np.ndarray,
    q_prev: np.ndarray,
    q: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    tip: np.ndarray,
    target: np.ndarray,
    ratio: float,
    extrapolate: bool,
    q_line: np.ndarray,
    base: np.ndarray,
    u: np.ndarray,
    length: float,
) -> np.ndarray:
    """The warm start of a step from ``q`` (tip at ``tip`` [m]) towards ``target`` [m], after a
    step from ``q_prev``; all configurations ``(n,)`` [rad] within ``[lo, hi]``.

    The candidates: :func:`extrapolated` (if ``extrapolate``) and, when ``q_line`` is not empty
    and ``target`` lies on its line (``base``, ``u``, ``length``; :func:`target_on_line`),
    :func:`scaled_bend`. The one whose tip lies closest to ``target`` if that is below ``ratio``
    times the distance from ``tip``; else ``q`` itself.
    """
    d0 = 0.0
    for r in range(3):
        d0 += (tip[r] - target[r]) ** 2
    best = q
    best_d = ratio * np.sqrt(d0)
    F = np.empty((axes.shape[0] + 2, 4, 4))
    if extrapolate:
        g = extrapolated(q_prev, q, lo, hi)
        d = tip_distance(origins, axes, g, target, F)
        if d < best_d:
            best, best_d = g, d
    if q_line.shape[0] == q.shape[0] and on_line(base, u, length, target):
        g = scaled_bend(q_line, base, u, length, q, tip, target, lo, hi)
        if g.shape[0] == q.shape[0]:
            d = tip_distance(origins, axes, g, target, F)
            if d < best_d:
                best, best_d = g, d
    return best


@kernel
def tip_distance(
    origins: np.ndarray, axes: np.ndarray, q: np.ndarray, target: np.ndarray, F: np.ndarray
) -> float:
    """Distance from the tip at ``q`` ``(n,)`` [rad] to ``target`` ``(3,)`` [m]; ``F``
    ``(n + 2, 4, 4)`` is scratch for the frames."""
    n = axes.shape[0]
    frames_into(origins, axes, q, F)
    d0 = F[n + 1, 0, 3] - target[0]
    d1 = F[n + 1, 1, 3] - target[1]
    d2 = F[n + 1, 2, 3] - target[2]
    return float(np.sqrt(d0 * d0 + d1 * d1 + d2 * d2))

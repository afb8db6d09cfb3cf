"""The tip's truncated velocity obstacle: the admissible tip velocity closest to the preferred one.

For each obstacle sphere (inflated by the tip's radius and the margin), the velocities that bring
the tip sphere into contact within the horizon ``t_s`` form a truncated collision cone (with
relative velocity for moving spheres). The admissible velocity is picked from a fixed candidate set
(the preferred velocity, then directions fanned around it at several speeds, then zero), ordered by
distance to the preferred velocity: the first candidate outside every cone wins. The candidate set
is fixed, so the choice is deterministic.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_POLAR = np.radians([0.0, 10.0, 20.0, 30.0, 45.0, 60.0, 75.0, 90.0, 110.0, 135.0, 160.0, 180.0])
_AZIMUTH = np.radians(np.arange(0.0, 360.0, 30.0))
SPEEDS = np.array([1.0, 0.6, 0.3])


def _unit_directions() -> np.ndarray:
    out = []
    for a in _POLAR:
        azs = [0.0] if a in (0.0, np.pi) else _AZIMUTH
        for b in azs:
            out.append([np.cos(a), np.sin(a) * np.cos(b), np.sin(a) * np.sin(b)])
    return np.array(out)


#: Candidate directions in the frame whose x axis is the preferred velocity, ``(k, 3)``.
DIRECTIONS = _unit_directions()


@njit(cache=True, inline="always")
def _segment_hits(p: np.ndarray, disp: np.ndarray, c: np.ndarray, rad: float) -> bool:
    """Whether the segment ``p → p + disp`` comes closer than ``rad`` to ``c``."""
    d0, d1, d2 = c[0] - p[0], c[1] - p[1], c[2] - p[2]
    den = disp[0] * disp[0] + disp[1] * disp[1] + disp[2] * disp[2]
    t = 0.0
    if den > 0.0:
        t = min(1.0, max(0.0, (d0 * disp[0] + d1 * disp[1] + d2 * disp[2]) / den))
    e0, e1, e2 = d0 - t * disp[0], d1 - t * disp[1], d2 - t * disp[2]
    return e0 * e0 + e1 * e1 + e2 * e2 < rad * rad


@njit(cache=True)
def _ranked(
    v_pref: np.ndarray, speed: float, directions: np.ndarray, speeds: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The candidate velocities ``(k·s, 3)`` [m/s] about ``v_pref`` (of norm ``speed`` > 0) and
    their order by distance to it (stable: ties keep the order of the table)."""
    cand, cost = _candidates(v_pref, speed, directions, speeds)
    return cand, np.argsort(cost, kind="mergesort")


#: :func:`first_velocity` picks this many candidates in turn by their cost before it sorts the
#: rest (the first is usually admissible, so sorting all 366 costs is mostly wasted).
_PICKED = 8


@njit(cache=True)
def _candidates(
    v_pref: np.ndarray, speed: float, directions: np.ndarray, speeds: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The candidate velocities ``(k·s, 3)`` [m/s] about ``v_pref`` (of norm ``speed`` > 0) and
    their squared distances to it ``(k·s,)``."""
    e1 = v_pref / speed
    ref = np.array([0.0, 0.0, 1.0]) if abs(e1[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e2 = np.cross(e1, ref)
    e2 /= np.sqrt(np.sum(e2 * e2))
    e3 = np.cross(e1, e2)
    k = directions.shape[0]
    ns = speeds.shape[0]
    cand = np.empty((k * ns, 3))
    cost = np.empty(k * ns)
    for s in range(ns):
        f = speed * speeds[s]
        for i in range(k):
            d0, d1, d2 = directions[i, 0], directions[i, 1], directions[i, 2]
            row = s * k + i
            c = 0.0
            for r in range(3):
                x = f * (d0 * e1[r] + d1 * e2[r] + d2 * e3[r])
                cand[row, r] = x
                c += (x - v_pref[r]) ** 2
            cost[row] = c
    return cand, cost


@njit(cache=True)
def _reachable(
    tip: np.ndarray,
    centers: np.ndarray,
    velocities: np.ndarray,
    radii: np.ndarray,
    reach: float,
    horizon: float,
) -> tuple[np.ndarray, int]:
    """Indices ``near[:m]`` of the spheres the tip can meet within the horizon: ``(near, m)``."""
    near = np.empty(centers.shape[0], dtype=np.int64)
    m = 0
    for i in range(centers.shape[0]):
        vi = velocities[i]
        lim = reach + radii[i] + np.sqrt(vi[0] ** 2 + vi[1] ** 2 + vi[2] ** 2) * horizon
        e0, e1_, e2_ = centers[i, 0] - tip[0], centers[i, 1] - tip[1], centers[i, 2] - tip[2]
        if e0 * e0 + e1_ * e1_ + e2_ * e2_ <= lim * lim:
            near[m] = i
            m += 1
    return near, m


@njit(cache=True)
def first_velocity(
    tip: np.ndarray,
    v_pref: np.ndarray,
    directions: np.ndarray,
    speeds: np.ndarray,
    centers: np.ndarray,
    velocities: np.ndarray,
    radii: np.ndarray,
    inflate: float,
    horizon: float,
) -> np.ndarray:
    """The first row of :func:`choose_velocities` when it keeps the berth, ``(1, 3)`` [m/s];
    no rows when no candidate keeps it (then every row of that list waives it, or there is none).

    The planner tries this candidate first and asks for the whole list only when the arm cannot
    follow it: the scan stops at the first admissible candidate instead of going on for the
    fall-backs.
    """
    speed = np.sqrt(np.sum(v_pref * v_pref))
    if speed == 0.0:
        return np.zeros((0, 3))
    cand, cost = _candidates(v_pref, speed, directions, speeds)
    near, m = _reachable(tip, centers, velocities, radii, speed * horizon + inflate, horizon)
    rel = np.empty(3)
    # the candidates in _ranked's order: the first _PICKED by repeated minimum (the lowest
    # index among equal costs, as the stable sort has it), then from the sort
    left = cost.copy()
    order = np.empty(0, dtype=np.int64)
    for rank in range(cost.shape[0]):
        if rank < _PICKED:
            idx = np.argmin(left)
            left[idx] = np.inf
        else:
            if rank == _PICKED:
                order = np.argsort(cost, kind="mergesort")
            idx = order[rank]
        v = cand[idx]
        soft = True
        for jj in range(m):
            i = near[jj]
            for r in range(3):
                rel[r] = (v[r] - velocities[i, r]) * horizon
            if _segment_hits(tip, rel, centers[i], radii[i] + inflate):
                soft = False
                break
        if soft:
            out = np.empty((1, 3))
            out[0] = v
            return out
    return np.zeros((0, 3))


@njit(cache=True)
def choose_velocities(
    tip: np.ndarray,
    v_pref: np.ndarray,
    directions: np.ndarray,
    speeds: np.ndarray,
    centers: np.ndarray,
    velocities: np.ndarray,
    radii: np.ndarray,
    inflate: float,
    horizon: float,
    count: int,
    inflate_hard: float = -1.0,
    count_hard: int = 0,
) -> np.ndarray:
    """The ``count`` admissible candidate velocities closest to ``v_pref`` [m/s], ``(k, 3)``.

    The first row is the truncated-VO choice; the others are fall-backs for the planner when the
    arm cannot follow the first (``k <= count``; no rows when nothing but standing still is
    admissible).

    Args:
        tip: Tip position ``(3,)`` [m]. v_pref: Preferred velocity ``(3,)`` [m/s].
        directions: Unit candidate directions in the preferred-velocity frame ``(k, 3)``.
        speeds: Speed factors of ``|v_pref|`` ``(s,)``.
        centers, velocities, radii: Obstacle spheres now ``(m, 3)``, ``(m, 3)`` [m/s], ``(m,)``.
        inflate: Tip radius, margin and berth [m]. horizon: Time horizon ``t_s`` [s].
        inflate_hard, count_hard: Up to ``count_hard`` further candidates that keep only this
            smaller inflation (the berth waived), listed after the others.

    Returns:
        The chosen velocities, best first: those keeping the berth, then those that do not.
    """
    speed = np.sqrt(np.sum(v_pref * v_pref))
    if speed == 0.0:
        return np.zeros((0, 3))
    cand, order = _ranked(v_pref, speed, directions, speeds)
    # only spheres the tip can reach within the horizon matter
    near, m = _reachable(tip, centers, velocities, radii, speed * horizon + inflate, horizon)
    out = np.empty((count, 3))
    extra = np.empty((max(count_hard, 0), 3))
    found = 0
    found_hard = 0
    rel = np.empty(3)
    for idx in order:
        v = cand[idx]
        soft = True
        hard = True
        for jj in range(m):
            i = near[jj]
            for r in range(3):
                rel[r] = (v[r] - velocities[i, r]) * horizon
            if soft and _segment_hits(tip, rel, centers[i], radii[i] + inflate):
                soft = False
                if found_hard >= count_hard:
                    break
            if not soft and _segment_hits(tip, rel, centers[i], radii[i] + inflate_hard):
                hard = False
                break
        if soft and found < count:
            out[found] = v
            found += 1
        elif not soft and hard and found_hard < count_hard:
            extra[found_hard] = v
            found_hard += 1
        if found == count and found_hard >= count_hard:
            break
    res = np.empty((found + found_hard, 3))
    res[:found] = out[:found]
    res[found:] = extra[:found_hard]
    return res

"""The solver's own checks of a configuration and of the motion between two (compiled).

These use the arm's exact capsules (not the sphere covers the solver plans with) against the
obstacle spheres. The independent check with FCL lives in :mod:`vofabrik.check`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik.geometry.distance import point_segment, segment_segment
from vofabrik.robot.kinematics import frames, transform_points


@njit(cache=True)
def clearance(origins, axes, cap_frame, cap_a, cap_b, cap_r, q, obs_c, obs_r, limit):
    """Smallest surface distance from the arm at ``q`` to obstacles and to itself [m].

    Pairs of capsules on the same or adjacent frames are skipped. Obstacle spheres farther than
    ``limit`` from a capsule's surface are skipped (the result is then ``min(true, limit)``).

    Returns:
        ``(clearance, kind, i, k)``: the distance, ``0`` for an obstacle (capsule ``i``, sphere
        ``k``) or ``1`` for the arm itself (capsules ``i`` and ``k``).
    """
    F = frames(origins, axes, q)
    a = transform_points(F, cap_frame, cap_a)
    b = transform_points(F, cap_frame, cap_b)
    best = limit
    kind, bi, bk = -1, -1, -1
    m = cap_r.shape[0]
    for i in range(m):
        # quick bound: sphere around the capsule
        mid = 0.5 * (a[i] + b[i])
        half = 0.5 * np.sqrt(np.sum((b[i] - a[i]) ** 2))
        for k in range(obs_c.shape[0]):
            dc = obs_c[k] - mid
            reach = half + cap_r[i] + obs_r[k] + best
            if np.sum(dc * dc) > reach * reach:
                continue
            d = point_segment(obs_c[k], a[i], b[i]) - cap_r[i] - obs_r[k]
            if d < best:
                best, kind, bi, bk = d, 0, i, k
        for k in range(i + 1, m):
            if abs(cap_frame[k] - cap_frame[i]) <= 1:
                continue
            d = segment_segment(a[i], b[i], a[k], b[k]) - cap_r[i] - cap_r[k]
            if d < best:
                best, kind, bi, bk = d, 1, i, k
    return best, kind, bi, bk


@njit(cache=True)
def motion_substeps(
    q0: np.ndarray,
    q1: np.ndarray,
    reach: np.ndarray,
    obs_speed: float,
    duration: float,
    resolution: float,
) -> int:
    """Sub-steps for the straight joint motion ``q0 → q1`` so no point moves > ``resolution``.

    A point of the arm moves at most ``Σ |Δq_j| reach_j`` over the motion, obstacles at most
    ``obs_speed × duration``.
    """
    disp = obs_speed * duration
    for j in range(q0.shape[0]):
        disp += abs(q1[j] - q0[j]) * reach[j]
    return max(1, int(np.ceil(disp / resolution)))


@njit(cache=True)
def motion_clearance(
    origins,
    axes,
    cap_frame,
    cap_a,
    cap_b,
    cap_r,
    q0,
    q1,
    t0,
    t1,
    obs_c,
    obs_r,
    obs_v,
    reach,
    resolution,
    limit,
):
    """Smallest clearance over the sub-steps of ``q0 → q1`` while time runs ``t0 → t1`` [s].

    Obstacles move with ``obs_v`` ``(m, 3)`` [m/s] from ``obs_c`` (their centres at time 0).
    The sub-steps are at most ``resolution`` [m] of point motion apart, endpoints included.

    Returns:
        ``(clearance, substeps)``.
    """
    vmax = 0.0
    for k in range(obs_v.shape[0]):
        vmax = max(vmax, np.sqrt(np.sum(obs_v[k] ** 2)))
    steps = motion_substeps(q0, q1, reach, vmax, t1 - t0, resolution)
    best = limit
    c = np.empty_like(obs_c)
    for s in range(steps + 1):
        u = s / steps
        q = q0 + u * (q1 - q0)
        t = t0 + u * (t1 - t0)
        for k in range(obs_c.shape[0]):
            c[k] = obs_c[k] + t * obs_v[k]
        d = clearance(origins, axes, cap_frame, cap_a, cap_b, cap_r, q, c, obs_r, best)[0]
        best = min(best, d)
    return best, steps


@njit(cache=True)
def near_spheres(
    origins, axes, cap_frame, cap_a, cap_b, cap_r, q, obs_c, obs_r, obs_v, t, duration, distance
):
    """Indices of the spheres that come within ``distance`` of the arm at ``q`` during a step.

    A sphere (at ``obs_c + t·obs_v``, moving for ``duration`` [s]) is kept when its surface comes
    within ``distance`` [m] of some capsule's surface, allowing for its own motion.
    """
    F = frames(origins, axes, q)
    a = transform_points(F, cap_frame, cap_a)
    b = transform_points(F, cap_frame, cap_b)
    m = cap_r.shape[0]
    keep = np.empty(obs_c.shape[0], dtype=np.int64)
    count = 0
    mids = 0.5 * (a + b)
    halves = np.empty(m)
    for i in range(m):
        halves[i] = 0.5 * np.sqrt(np.sum((b[i] - a[i]) ** 2))
    for k in range(obs_c.shape[0]):
        c = obs_c[k] + t * obs_v[k]
        slack = distance + obs_r[k] + np.sqrt(np.sum(obs_v[k] ** 2)) * duration
        for i in range(m):
            lim = halves[i] + cap_r[i] + slack
            dc = c - mids[i]
            if np.sum(dc * dc) > lim * lim:
                continue
            if point_segment(c, a[i], b[i]) - cap_r[i] <= slack:
                keep[count] = k
                count += 1
                break
    return keep[:count]


@njit(cache=True)
def motion_bound(q0: np.ndarray, q1: np.ndarray, reach: np.ndarray) -> float:
    """Bound on how far any point of the arm moves along ``q0 → q1`` [m]."""
    disp = 0.0
    for j in range(q0.shape[0]):
        disp += abs(q1[j] - q0[j]) * reach[j]
    return disp

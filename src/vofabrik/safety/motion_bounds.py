"""Bounds of a straight joint motion for the motion check (:mod:`vofabrik.safety.motion`), compiled:
how far and how fast each capsule's points can move over it (first order), their velocities and
an acceleration bound at a configuration (second order), and how far the capsules travel.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.robot.kinematics import frames, transform_points
from vofabrik.safety.configuration import motion_bound


@njit(cache=True)
def _offsets(origins):
    """The length of each fixed joint offset ``origins[k]``'s translation [m], ``(n + 1,)``."""
    seg = np.empty(origins.shape[0])
    for k in range(origins.shape[0]):
        o = origins[k]
        seg[k] = np.sqrt(o[0, 3] ** 2 + o[1, 3] ** 2 + o[2, 3] ** 2)
    return seg


@njit(cache=True, inline="always")
def _first_lever(cap_a, cap_b, i, f, seg):
    """Capsule ``i``'s farthest end point from its frame ``f``'s origin, plus the tip offset
    when ``f`` is the tip frame: its lever about the nearest joint before it [m]."""
    lever = max(
        np.sqrt(cap_a[i, 0] ** 2 + cap_a[i, 1] ** 2 + cap_a[i, 2] ** 2),
        np.sqrt(cap_b[i, 0] ** 2 + cap_b[i, 1] ** 2 + cap_b[i, 2] ** 2),
    )
    n = seg.shape[0] - 1
    if f == n + 1:  # the tip frame sits the tip offset beyond the last pivot
        lever += seg[n]
    return lever


@njit(cache=True)
def capsule_motion_table(origins, cap_frame, cap_a, cap_b, q0, q1):
    """Bounds on how far the joints from ``j`` on move each capsule along ``q0 → q1`` [m].

    Returns ``(m, n + 1)``: entry ``[k, j]`` bounds the motion of capsule ``k``'s points caused by
    joints ``j, j + 1, ...`` alone, ``Σ_{j' ≥ j} |Δq_j'| × lever``, the lever being the chain
    length from joint ``j'``'s pivot to the capsule's farthest point (a bound that holds in every
    configuration). Column 0 is :func:`capsule_motion_bounds`. The joints before frame ``f``
    move frame ``f`` and everything after it rigidly, so relative to the frame ``f`` of another
    capsule (``f`` below capsule ``k``'s frame) capsule ``k``'s points move by at most
    ``[k, f]``: the bound on how fast a capsule pair's distance can change.
    """
    out = np.zeros((cap_frame.shape[0], q0.shape[0] + 1))
    _motion_table_into(_offsets(origins), cap_frame, cap_a, cap_b, q0, q1, out)
    return out


@kernel
def _motion_table_into(seg, cap_frame, cap_a, cap_b, q0, q1, out) -> None:
    """:func:`capsule_motion_table` into ``out`` (zeros), from the offsets ``seg``."""
    n = q0.shape[0]
    for i in range(cap_frame.shape[0]):
        f = cap_frame[i]
        lever = _first_lever(cap_a, cap_b, i, f, seg)
        acc = 0.0
        for j in range(min(f, n) - 1, -1, -1):  # joints before frame f, nearest first
            acc += abs(q1[j] - q0[j]) * lever
            out[i, j] = acc
            lever += seg[j]


@njit(cache=True)
def capsule_motion_bounds(origins, cap_frame, cap_a, cap_b, q0, q1):
    """Bound on how far each capsule's points move along ``q0 → q1`` [m], ``(m,)``.

    Joint ``j`` moves a capsule on frame ``f > j`` by at most ``|Δq_j|`` times the chain length
    from its pivot to the capsule's farthest point (a bound that holds in every configuration);
    see :func:`capsule_motion_table` for the bound relative to another capsule.
    """
    return capsule_motion_table(origins, cap_frame, cap_a, cap_b, q0, q1)[:, 0].copy()


@njit(cache=True)
def capsule_accel_table(origins, cap_frame, cap_a, cap_b, q0, q1):
    """Bounds on each capsule point's acceleration along ``q0 + u (q1 - q0)``, ``(m, n + 1)``.

    [m per unit ``u`` squared.] A point ``e`` on frame ``f`` moves at ``Σ_j Δq_j ω_j × (e - o_j)``
    (joints ``j < f``, world axis ``ω_j``, pivot ``o_j``). Differentiating once more: axis ``j``
    turns at most ``S_j = Σ_{i<j} |Δq_i|`` fast, and ``e - o_j`` changes at most
    ``S_j L_j + Σ_{i≥j} |Δq_i| L_i`` fast (``L_j`` the lever of :func:`capsule_motion_table`), so
    ``|ë| ≤ Σ_j |Δq_j| L_j (3 S_j + |Δq_j|)``. Entry ``[k, J]`` sums the joints ``j ≥ J``: it
    bounds the acceleration of capsule ``k``'s points relative to frame ``J`` (the sub-chain's
    own ``S_j`` are no larger than these).
    """
    n = q0.shape[0]
    out = np.zeros((cap_frame.shape[0], n + 1))
    _accel_table_into(_offsets(origins), cap_frame, cap_a, cap_b, q0, q1, np.zeros(n + 1), out)
    return out


@kernel
def _accel_table_into(seg, cap_frame, cap_a, cap_b, q0, q1, pre, out) -> None:
    """:func:`capsule_accel_table` into ``out`` (zeros), from the offsets ``seg``; ``pre``
    ``(n + 1,)`` (zeros) is scratch."""
    n = q0.shape[0]
    for j in range(n):  # pre[j] = S_j
        pre[j + 1] = pre[j] + abs(q1[j] - q0[j])
    for i in range(cap_frame.shape[0]):
        f = cap_frame[i]
        lever = _first_lever(cap_a, cap_b, i, f, seg)
        acc = 0.0
        for j in range(min(f, n) - 1, -1, -1):
            w = abs(q1[j] - q0[j])
            acc += w * lever * (3.0 * pre[j] + w)
            out[i, j] = acc
            lever += seg[j]


@njit(cache=True)
def endpoint_velocities(F, axes, cap_frame, a, b, dq):
    """Velocities of the capsules' end points per unit ``u`` of the joint motion ``dq``.

    ``F``: the frames at the current configuration (:func:`vofabrik.robot.kinematics.frames`),
    ``a``, ``b``: the end points there ``(m, 3)`` [m]. Returns ``(vel, rel)``: ``vel`` ``(m, 2, 3)``
    the world velocities of ``a`` and ``b``; ``rel`` ``(m, n + 1)``, entry ``[k, J]`` the larger
    end point speed of capsule ``k`` due to joints ``J, J + 1, ...`` alone (its speed relative to
    frame ``J``).
    """
    n = axes.shape[0]
    m = cap_frame.shape[0]
    vel = np.zeros((m, 2, 3))
    rel = np.zeros((m, n + 1))
    for i in range(m):
        va0, va1, va2, vb0, vb1, vb2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        for j in range(min(cap_frame[i], n) - 1, -1, -1):
            if dq[j] != 0.0:
                R = F[j + 1]
                w0 = (R[0, 0] * axes[j, 0] + R[0, 1] * axes[j, 1] + R[0, 2] * axes[j, 2]) * dq[j]
                w1 = (R[1, 0] * axes[j, 0] + R[1, 1] * axes[j, 1] + R[1, 2] * axes[j, 2]) * dq[j]
                w2 = (R[2, 0] * axes[j, 0] + R[2, 1] * axes[j, 1] + R[2, 2] * axes[j, 2]) * dq[j]
                r0, r1, r2 = a[i, 0] - R[0, 3], a[i, 1] - R[1, 3], a[i, 2] - R[2, 3]
                va0 += w1 * r2 - w2 * r1
                va1 += w2 * r0 - w0 * r2
                va2 += w0 * r1 - w1 * r0
                r0, r1, r2 = b[i, 0] - R[0, 3], b[i, 1] - R[1, 3], b[i, 2] - R[2, 3]
                vb0 += w1 * r2 - w2 * r1
                vb1 += w2 * r0 - w0 * r2
                vb2 += w0 * r1 - w1 * r0
            rel[i, j] = np.sqrt(
                max(va0 * va0 + va1 * va1 + va2 * va2, vb0 * vb0 + vb1 * vb1 + vb2 * vb2)
            )
        vel[i, 0, 0], vel[i, 0, 1], vel[i, 0, 2] = va0, va1, va2
        vel[i, 1, 0], vel[i, 1, 1], vel[i, 1, 2] = vb0, vb1, vb2
    return vel, rel


@njit(cache=True, inline="always")
def _quadratic_horizon(g, speed, accel):
    """Largest ``h ≥ 0`` with ``speed h + accel h² / 2 ≤ g`` (``g ≥ 0``, ``speed, accel ≥ 0``)."""
    den = speed + np.sqrt(speed * speed + 2.0 * accel * g)
    if den <= 0.0:
        return np.inf
    return 2.0 * g / den


@kernel
def _plane_horizon(a, b, va, vb, rad, c, vc, accel, floor):
    """How far along the motion a capsule stays ``floor`` clear of a sphere, to second order.

    The plane through the capsule axis's closest point to the sphere centre ``c``, normal to
    the line between them, has the whole axis segment on the far side. The capsule keeps the
    clearance while both end points ``a``, ``b`` (velocities ``va``, ``vb``) stay ``rad + floor``
    beyond the plane, ``rad`` the sum of the two radii; the plane moves with the sphere
    (velocity ``vc``; all per unit ``u``). Each end point's offset is at least
    ``g0 + h ġ0 - accel h² / 2`` (``accel``: :func:`capsule_accel_table`). Returns the largest
    ``h`` where both bounds are ``≥ 0`` (0 when either end point starts below).
    """
    ab0, ab1, ab2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    den = ab0 * ab0 + ab1 * ab1 + ab2 * ab2
    t = 0.0
    if den > 0.0:
        t = ((c[0] - a[0]) * ab0 + (c[1] - a[1]) * ab1 + (c[2] - a[2]) * ab2) / den
        t = min(1.0, max(0.0, t))
    n0, n1, n2 = a[0] + t * ab0 - c[0], a[1] + t * ab1 - c[1], a[2] + t * ab2 - c[2]
    ln = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if ln <= 0.0:
        return 0.0
    n0, n1, n2 = n0 / ln, n1 / ln, n2 / ln
    h = np.inf
    for e, v in ((a, va), (b, vb)):
        g0 = n0 * (e[0] - c[0]) + n1 * (e[1] - c[1]) + n2 * (e[2] - c[2]) - rad - floor
        if g0 < 0.0:
            return 0.0
        s = n0 * (v[0] - vc[0]) + n1 * (v[1] - vc[1]) + n2 * (v[2] - vc[2])
        if accel > 0.0:
            he = (s + np.sqrt(s * s + 2.0 * accel * g0)) / accel
        elif s < 0.0:
            he = g0 / -s
        else:
            he = np.inf
        h = min(h, he)
    return h


@njit(cache=True)
def kinematics(arm, q, dq):
    """The capsules' end points at ``q`` and their velocities (:func:`endpoint_velocities`)."""
    origins, axes, cap_frame, cap_a, cap_b, _ = arm
    F = frames(origins, axes, q)
    a = transform_points(F, cap_frame, cap_a)
    b = transform_points(F, cap_frame, cap_b)
    vel, rel = endpoint_velocities(F, axes, cap_frame, a, b, dq)
    return a, b, vel, rel


@njit(cache=True)
def second_order(arm, kin, acc, spheres, pairs, state, floor, u):
    """Extend ``safe`` by the pairs' second-order bounds from the configuration ``u`` along the
    motion; the least ``safe``.

    ``arm = (origins, axes, cap_frame, cap_a, cap_b, cap_r)``; ``kin``: :func:`kinematics` at
    that configuration; ``spheres = (c, obs_r, vc)``: the centres at its time, radii,
    velocities per unit ``u``. A capsule's points move from there by at most ``V h + A h² / 2``
    over ``h`` of the motion (``V`` its end points' larger speed, relative to the sphere or to
    the other capsule's frame; ``A`` from :func:`capsule_accel_table`). A sphere pair held by
    the margin (its floor below ``floor``) also gets :func:`_plane_horizon`, which needs no
    slack above the floor.
    """
    cap_frame, cap_r = arm[2], arm[5]
    a, b, vel, rel = kin
    c, obs_r, vc = spheres
    pi, pk, n_obs = pairs
    _, fl, _, safe, d_a = state
    lo = np.inf
    for p in range(pi.shape[0]):
        if safe[p] < 1.0:
            i, k = pi[p], pk[p]
            g = d_a[p] - fl[p]
            if p < n_obs:
                w = vc[k]
                sa = (vel[i, 0, 0] - w[0]) ** 2 + (vel[i, 0, 1] - w[1]) ** 2
                sb = (vel[i, 1, 0] - w[0]) ** 2 + (vel[i, 1, 1] - w[1]) ** 2
                sa += (vel[i, 0, 2] - w[2]) ** 2
                sb += (vel[i, 1, 2] - w[2]) ** 2
                h = _quadratic_horizon(g, np.sqrt(max(sa, sb)), acc[i, 0])
                if fl[p] < floor:
                    rad = cap_r[i] + obs_r[k]
                    hp = _plane_horizon(
                        a[i], b[i], vel[i, 0], vel[i, 1], rad, c[k], w, acc[i, 0], fl[p]
                    )
                    h = max(h, hp)
            else:
                lo_c, hi_c = (i, k) if cap_frame[i] < cap_frame[k] else (k, i)
                f = cap_frame[lo_c]
                h = _quadratic_horizon(g, rel[hi_c, f], acc[hi_c, f])
            safe[p] = max(safe[p], u + h)
        lo = min(lo, safe[p])
    return lo


@njit(cache=True)
def capsule_travel(origins, axes, cap_frame, cap_a, cap_b, cap_r, q0, q1):
    """How far each capsule's points can move along ``q0 → q1`` [m], ``(m,)``.

    The first-order bound (:func:`capsule_motion_table`) capped by the capsule's speed at ``q0``
    plus half its acceleration bound (:func:`capsule_accel_table`): the travel
    :func:`motion_clearance` builds each capsule's sphere list with (computed the same way), so
    every sphere on a list lies within ``max(travel) + need`` of the arm at ``q0``, and so does
    every sphere within ``need`` of it at ``q1``.
    """
    _, _, _, rel0 = kinematics((origins, axes, cap_frame, cap_a, cap_b, cap_r), q0, q1 - q0)
    tab = capsule_motion_table(origins, cap_frame, cap_a, cap_b, q0, q1)
    acc = capsule_accel_table(origins, cap_frame, cap_a, cap_b, q0, q1)
    out = np.empty(cap_r.shape[0])
    for i in range(cap_r.shape[0]):
        out[i] = min(tab[i, 0], rel0[i, 0] + 0.5 * acc[i, 0])
    return out


@njit(cache=True)
def motion_reach(
    origins, axes, cap_frame, cap_a, cap_b, cap_r, q0, q1, reach, need, resolution, near, static
):
    """How far the check of ``q0 → q1`` reaches from the arm at ``q0``: ``(bound, fits)``.

    ``bound`` [m]: the whole-arm bound :func:`vofabrik.safety.configuration.motion_bound`
    (``reach``: per joint, the chain's length beyond it); for static spheres, where that bound
    leaves the ``near`` distance [m], the capsules' own travel (:func:`capsule_travel`) instead.
    ``fits``: whether every sphere the check needs lies within ``near`` of the arm at ``q0``
    (``2 bound + need + resolution``, or for static spheres ``bound + need``), so a list of the
    spheres within ``near`` serves the end check and the motion check as a new query would.
    """
    bound = motion_bound(q0, q1, reach)
    fits = 2.0 * bound + need + resolution <= near
    if static and bound + need + 1e-9 > near:
        travel = capsule_travel(origins, axes, cap_frame, cap_a, cap_b, cap_r, q0, q1)
        bound = 0.0
        for k in range(travel.shape[0]):
            bound = max(bound, travel[k])
    if static and bound + need + 1e-9 <= near:
        fits = True
    return bound, fits

"""The solver's check of a straight joint motion: per-pair conservative advancement (compiled).

Every pair that can matter over the motion (a capsule and a sphere, or two capsules on frames
more than one apart) gets a bound on how fast its distance can change (distance is 1-Lipschitz
in the relative motion of the two bodies) and, from each accepted configuration, a second-order
bound (the points' velocities there and a bound on their acceleration). From those each pair is
proved clear for some way ahead; the next configuration is checked beyond that, and the stretch
in between is proved from both of its ends. See ``docs/algorithm.md`` (step 3) for the guarantee.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.geometry.distance import point_segment, segment_segment
from vofabrik.robot.kinematics import frames, transform_points
from vofabrik.safety.configuration import (
    bounding_into,
    capsule_lists,
    motion_bound,
    pair_lower_bound,
)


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


#: The motion check places its next configuration this many times as far as every pair is
#: The motion check places its next configuration this many times as far as every pair is
#: already proved clear (the two-sided bound then covers the stretch in between).
REACH_AHEAD = 2.0
#: Deepest halving of one stretch of the motion check before it gives up (a failure).
_MAX_SPLITS = 30
#: Most configurations one motion check evaluates before it gives up (a failure).
_MAX_CHECKED = 5000


@njit(cache=True)
def _motion_pairs(cap_frame, self_check, start, idx, tab, obs_v, duration):
    """The pairs and the rate [m per unit of motion] at which each pair's distance can change.

    Capsule ``i`` against each sphere of its list (``start``, ``idx``: CSR; the rate: the
    capsule's bound ``tab[i, 0]`` plus the sphere's travel), then every capsule pair of
    ``self_check`` (``Robot.self_check``: never on the same or adjacent frames; the outer
    capsule's bound relative to the inner one's frame ``f``, ``tab[outer, f]``). Returns
    ``(pi, pk, n_obs, rate)``: the pairs' capsule and sphere or second capsule, how many are
    sphere pairs (they come first), the rates.
    """
    m = cap_frame.shape[0]
    n_obs = idx.shape[0]
    n_self = 0
    for i in range(m):
        for k in range(i + 1, m):
            if self_check[i, k]:
                n_self += 1
    pi = np.empty(n_obs + n_self, dtype=np.int64)
    pk = np.empty(n_obs + n_self, dtype=np.int64)
    rate = np.empty(n_obs + n_self)
    p = 0
    for i in range(m):
        for s in range(start[i], start[i + 1]):
            k = idx[s]
            vk = np.sqrt(obs_v[k, 0] ** 2 + obs_v[k, 1] ** 2 + obs_v[k, 2] ** 2)
            pi[p], pk[p], rate[p] = i, k, tab[i, 0] + vk * duration
            p += 1
    for i in range(m):
        for k in range(i + 1, m):
            if not self_check[i, k]:
                continue
            lo, hi = (i, k) if cap_frame[i] < cap_frame[k] else (k, i)
            pi[p], pk[p], rate[p] = i, k, tab[hi, cap_frame[lo]]
            p += 1
    return pi, pk, n_obs, rate


@kernel
def _exact(geo, pairs, p):
    """Pair ``p``'s distance [m]; ``geo = (a, b, cap_r, c, obs_r)``, ``pairs = (pi, pk, n_obs)``."""
    a, b, cap_r, c, obs_r = geo
    pi, pk, n_obs = pairs
    i, k = pi[p], pk[p]
    if p < n_obs:
        return point_segment(c[k], a[i], b[i]) - cap_r[i] - obs_r[k]
    return segment_segment(a[i], b[i], a[k], b[k]) - cap_r[i] - cap_r[k]


@kernel
def _start_values(geo, pairs, rate, need, out, bs):
    """Each pair's distance at the start into ``out`` [m]; the smallest and its pair.

    A capsule pair keeps its bounding-sphere bound when that is no less than the smallest so
    far and stays ``need`` clear over the whole motion at its rate. ``bs`` ``(capsules, 4)``:
    scratch for the capsules' bounding spheres
    (:func:`vofabrik.safety.configuration.bounding_into`).
    """
    a, b, cap_r, c, obs_r = geo
    pi, pk, n_obs = pairs
    best, arg = np.inf, -1
    for p in range(n_obs):
        i, k = pi[p], pk[p]
        d = point_segment(c[k], a[i], b[i]) - cap_r[i] - obs_r[k]
        out[p] = d
        if d < best:
            best, arg = d, p
    bounding_into(a, b, cap_r, bs)
    for p in range(n_obs, pi.shape[0]):
        i, k = pi[p], pk[p]
        lb = pair_lower_bound(bs, i, k)
        if lb >= best and lb - need >= rate[p]:
            out[p] = lb
            continue
        d = segment_segment(a[i], b[i], a[k], b[k]) - cap_r[i] - cap_r[k]
        out[p] = d
        if d < best:
            best, arg = d, p
    return best, arg


@njit(cache=True, inline="always")
def _keep_bound(v, best, lim, fl, rate, safe, u_a, u_b):
    """Whether a pair's lower bound ``v`` at ``u_b`` does instead of its distance: it changes
    neither the smallest distance nor the verdict, and proves the stretch from ``u_a`` (the pair
    proved to ``u_b`` already, or ``v`` keeps it ``fl`` clear to the end at its rate)."""
    return v >= best and v >= lim and (safe >= u_b or v - fl >= rate * (1.0 - u_a))


@kernel
def _next_values(geo, pairs, state, u_a, u_b, arg, out, bs):
    """Each pair's distance at ``u_b`` (or a lower bound where one is enough) into ``out`` [m].

    ``state = (rate, fl, lim, safe, d_a)``: the pairs' rates, floors, what each must keep at a
    checked configuration, how far each is proved clear, and their values at the last accepted
    configuration ``u_a``. ``arg``: the pair closest at ``u_a``, computed first so that the
    running minimum prunes the rest. A pair keeps the bound ``d_a - rate (u_b - u_a)`` (for two
    capsules the larger of that and their bounding-sphere bound) when :func:`_keep_bound`.
    Returns ``(best, arg, status)``: the smallest distance and its pair, and 0 when some pair is
    below its ``lim`` (the values then partly missing), 1 when every pair is proved above its
    floor between ``u_a`` and ``u_b`` (two-sided), 2 otherwise. ``bs``: scratch as for
    :func:`_start_values`.
    """
    a, b, cap_r, c, obs_r = geo
    pi, pk, n_obs = pairs
    rate, fl, lim, safe, d_a = state
    span = u_b - u_a
    best, new_arg, status = np.inf, -1, 1
    if arg >= 0:
        best = _exact(geo, pairs, arg)
        new_arg = arg
        out[arg] = best
        if best < lim[arg]:
            return best, new_arg, 0
        if safe[arg] < u_b and d_a[arg] + best - rate[arg] * span < 2.0 * fl[arg]:
            status = 2
    bounding_into(a, b, cap_r, bs)
    for p in range(pi.shape[0]):
        if p == arg:
            continue
        i, k = pi[p], pk[p]
        v = d_a[p] - rate[p] * span
        if p >= n_obs:
            v = max(v, pair_lower_bound(bs, i, k))
        if _keep_bound(v, best, lim[p], fl[p], rate[p], safe[p], u_a, u_b):
            out[p] = v
            continue
        if p < n_obs:
            d = point_segment(c[k], a[i], b[i]) - cap_r[i] - obs_r[k]
        else:
            d = segment_segment(a[i], b[i], a[k], b[k]) - cap_r[i] - cap_r[k]
        out[p] = d
        if d < best:
            best, new_arg = d, p
        if d < lim[p]:
            return best, new_arg, 0
        if status == 1 and safe[p] < u_b and d_a[p] + d - rate[p] * span < 2.0 * fl[p]:
            status = 2
    return best, new_arg, status


@kernel
def _proved(state, u_a, d_b, u_b):
    """Whether every pair is proved above its floor between ``u_a`` and ``u_b`` (two-sided)."""
    rate, fl, _, safe, d_a = state
    span = u_b - u_a
    for p in range(fl.shape[0]):
        if safe[p] < u_b and d_a[p] + d_b[p] - rate[p] * span < 2.0 * fl[p]:
            return False
    return True


@kernel
def _accept(state, d_b, u):
    """Make ``d_b`` (at ``u``) the last accepted values and extend ``safe`` from them
    (first order); the least ``safe``."""
    rate, fl, _, safe, d_a = state
    lo = np.inf
    for p in range(fl.shape[0]):
        d = d_b[p]
        d_a[p] = d
        if rate[p] > 0.0:
            safe[p] = max(safe[p], u + (d - fl[p]) / rate[p])
        else:
            safe[p] = np.inf
        lo = min(lo, safe[p])
    return lo


@njit(cache=True)
def _kinematics(arm, q, dq):
    """The capsules' end points at ``q`` and their velocities (:func:`endpoint_velocities`)."""
    origins, axes, cap_frame, cap_a, cap_b, _ = arm
    F = frames(origins, axes, q)
    a = transform_points(F, cap_frame, cap_a)
    b = transform_points(F, cap_frame, cap_b)
    vel, rel = endpoint_velocities(F, axes, cap_frame, a, b, dq)
    return a, b, vel, rel


@njit(cache=True)
def _second_order(arm, kin, acc, spheres, pairs, state, floor, u):
    """Extend ``safe`` by the pairs' second-order bounds from the configuration ``u`` along the
    motion; the least ``safe``.

    ``arm = (origins, axes, cap_frame, cap_a, cap_b, cap_r)``; ``kin``: :func:`_kinematics` at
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
def _centres(obs_c, obs_v, t, out):
    """The sphere centres at time ``t`` [s] into ``out`` ``(k, 3)``."""
    for k in range(obs_c.shape[0]):
        for r in range(3):
            out[k, r] = obs_c[k, r] + t * obs_v[k, r]
    return out


@njit(cache=True)
def capsule_travel(origins, axes, cap_frame, cap_a, cap_b, cap_r, q0, q1):
    """How far each capsule's points can move along ``q0 → q1`` [m], ``(m,)``.

    The first-order bound (:func:`capsule_motion_table`) capped by the capsule's speed at ``q0``
    plus half its acceleration bound (:func:`capsule_accel_table`): the travel
    :func:`motion_clearance` builds each capsule's sphere list with (computed the same way), so
    every sphere on a list lies within ``max(travel) + need`` of the arm at ``q0``, and so does
    every sphere within ``need`` of it at ``q1``.
    """
    _, _, _, rel0 = _kinematics((origins, axes, cap_frame, cap_a, cap_b, cap_r), q0, q1 - q0)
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


@njit(cache=True)
def motion_clearance(
    origins,
    axes,
    cap_frame,
    cap_a,
    cap_b,
    cap_r,
    self_check,
    q0,
    q1,
    t0,
    t1,
    obs_c,
    obs_r,
    obs_v,
    resolution,
    need,
    margin,
):
    """Check the straight joint motion ``q0 → q1`` while time runs ``t0 → t1`` [s].

    Obstacles move with ``obs_v`` ``(m, 3)`` [m/s] from ``obs_c`` (their centres at time 0).
    The pairs: each capsule against the spheres that can come within ``need`` [m] of it over
    the motion, and every pair of capsules that ``self_check`` ``(m, m)`` bool marks
    (``Robot.self_check``: never on the same or adjacent frames, nor allowed collisions). Each
    pair's distance changes by at most its *rate* times the fraction of the motion covered
    (distance is 1-Lipschitz in the motion): the capsule's bound (:func:`capsule_motion_table`,
    capped by its speed at ``q0`` plus :func:`capsule_accel_table`) plus the sphere's own
    speed, or for two capsules the outer one's bound relative to the inner one's frame. Each
    pair has a *floor*, ``need - resolution / 2``, and must be ``need`` clear at every
    configuration checked; a pair less than ``need`` clear at ``q0`` (only a run's start can
    be: it is accepted from the margin) has ``margin`` for both. The end must be ``need``
    clear (the next motion starts there).

    From the last accepted configuration (values ``d_a``), each pair is proved above its floor
    for ``(d_a - floor) / rate`` of the motion further, or further by :func:`_second_order`. The
    next configuration is placed :data:`REACH_AHEAD` times as far as the least of these (at
    least ``resolution`` of motion at the largest rate), and the stretch to it, whose end has
    values ``d_b``, holds each pair at least ``(d_a + d_b - rate × length) / 2`` clear
    (two-sided). A stretch not proved so is halved (at most :data:`_MAX_SPLITS` times).

    Returns:
        ``(ok, clearance, checked)``. ``ok``: every checked configuration is ``need`` clear and
        every configuration of the motion ``need - resolution / 2`` clear, except that pairs
        less than ``need`` clear at ``q0`` keep ``margin`` (checked and in between).
        ``clearance``: the smallest clearance of the configurations checked [m], ``q0`` included
        (on failure: a clearance below what was needed, at the configuration that failed).
        ``checked``: how many configurations were evaluated.
    """
    arm = (origins, axes, cap_frame, cap_a, cap_b, cap_r)
    duration = t1 - t0
    dq = q1 - q0
    vmax = 0.0
    vc = np.empty((obs_v.shape[0], 3))  # per unit of motion
    for k in range(obs_v.shape[0]):
        vmax = max(vmax, np.sqrt(obs_v[k, 0] ** 2 + obs_v[k, 1] ** 2 + obs_v[k, 2] ** 2))
        for r in range(3):
            vc[k, r] = obs_v[k, r] * duration
    c = _centres(obs_c, obs_v, t0, np.empty_like(obs_c))
    kin0 = _kinematics(arm, q0, dq)
    a, b, _, rel0 = kin0
    tab = capsule_motion_table(origins, cap_frame, cap_a, cap_b, q0, q1)
    acc = capsule_accel_table(origins, cap_frame, cap_a, cap_b, q0, q1)
    # a capsule's speed anywhere along the motion is at most its speed at q0 plus `acc`, its
    # travel at most that speed plus half `acc`: both often far below the first-order bound
    travel = np.empty(cap_r.shape[0])
    for i in range(cap_r.shape[0]):
        travel[i] = min(tab[i, 0], rel0[i, 0] + 0.5 * acc[i, 0])
        for j in range(tab.shape[1]):
            tab[i, j] = min(tab[i, j], rel0[i, j] + acc[i, j])
    # capsule i and a sphere close in by at most travel[i] + the spheres' travel
    start, idx = capsule_lists(a, b, cap_r, c, obs_r, travel + (vmax * duration + need))
    pi, pk, n_obs, rate = _motion_pairs(cap_frame, self_check, start, idx, tab, obs_v, duration)
    pairs = (pi, pk, n_obs)
    P = pi.shape[0]
    floor = need - 0.5 * resolution
    d_a = np.empty(P)
    bs = np.empty((cap_r.shape[0], 4))  # the capsules' bounding spheres (scratch)
    best, arg = _start_values((a, b, cap_r, c, obs_r), pairs, rate, need, d_a, bs)
    checked = 1
    fl = np.full(P, floor)
    lim = np.full(P, need)
    max_rate = 0.0
    for p in range(P):
        if d_a[p] < need:
            fl[p] = margin
            lim[p] = margin
            if d_a[p] < margin:
                return False, best, checked
        max_rate = max(max_rate, rate[p])
    if max_rate <= 0.0:  # nothing moves: the end is the start
        return best >= need, best, checked
    state = (rate, fl, lim, np.zeros(P), d_a)
    state_end = (rate, fl, np.full(P, need), state[3], d_a)  # the end must be `need` clear
    lo = _accept(state, d_a.copy(), 0.0)
    if lo < 1.0:
        lo = _second_order(arm, kin0, acc, (c, obs_r, vc), pairs, state, floor, 0.0)
    u_a = 0.0
    stack_u = np.empty(_MAX_SPLITS + 1)
    stack_d = np.empty((2, P))  # grown on demand
    top = -1
    while u_a < 1.0:
        if top < 0:  # nothing pending: advance
            u_b = min(1.0, u_a + max(REACH_AHEAD * (lo - u_a), resolution / max_rate))
        elif top < _MAX_SPLITS:  # the pending stretch was not proved: its middle first
            u_b = 0.5 * (u_a + stack_u[top])
        else:
            return False, best, checked
        if checked >= _MAX_CHECKED:
            return False, best, checked
        top += 1
        if top >= stack_d.shape[0]:
            grown = np.empty((2 * stack_d.shape[0], P))
            grown[: stack_d.shape[0]] = stack_d
            stack_d = grown
        F = frames(origins, axes, q0 + u_b * dq)
        a = transform_points(F, cap_frame, cap_a)
        b = transform_points(F, cap_frame, cap_b)
        _centres(obs_c, obs_v, t0 + u_b * duration, c)
        geo = (a, b, cap_r, c, obs_r)
        st = state_end if u_b >= 1.0 else state
        d, arg_b, status = _next_values(geo, pairs, st, u_a, u_b, arg, stack_d[top], bs)
        checked += 1
        best = min(best, d)
        if status == 0:
            return False, best, checked
        stack_u[top] = u_b
        if status == 2:
            continue
        # accept it and every pending configuration whose stretch is then proved
        while True:
            u_a = stack_u[top]
            lo = _accept(state, stack_d[top], u_a)
            if lo < 1.0:
                _centres(obs_c, obs_v, t0 + u_a * duration, c)
                sph = (c, obs_r, vc)
                kin = _kinematics(arm, q0 + u_a * dq, dq)
                lo = _second_order(arm, kin, acc, sph, pairs, state, floor, u_a)
            top -= 1
            if top < 0 or not _proved(state, u_a, stack_d[top], stack_u[top]):
                break
        arg = arg_b
    return True, best, checked

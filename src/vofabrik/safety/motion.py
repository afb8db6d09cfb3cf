"""The solver's check of a straight joint motion: per-pair conservative advancement (compiled).

Every pair that can matter over the motion (a capsule and a sphere, or two capsules on frames
more than one apart) gets a bound on how fast its distance can change (distance is 1-Lipschitz
in the relative motion of the two bodies) and, from each accepted configuration, a second-order
bound (the points' velocities there and a bound on their acceleration). From those each pair is
proved clear for some way ahead; the next configuration is checked beyond that, and the stretch
in between is proved from both of its ends. See ``docs/algorithm.md`` (step 3) for the guarantee.
The bounds come from :mod:`vofabrik.safety.motion_bounds`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.geometry.distance import point_segment, segment_segment
from vofabrik.robot.kinematics import frames, transform_points
from vofabrik.safety.configuration import bounding_into, capsule_lists, pair_lower_bound
from vofabrik.safety.motion_bounds import (
    capsule_accel_table,
    capsule_motion_table,
    kinematics,
    second_order,
)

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
def _centres(obs_c, obs_v, t, out):
    """The sphere centres at time ``t`` [s] into ``out`` ``(k, 3)``."""
    for k in range(obs_c.shape[0]):
        for r in range(3):
            out[k, r] = obs_c[k, r] + t * obs_v[k, r]
    return out


# Kept whole: the advancement loop (94 lines), each of its stages a helper already.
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
    for ``(d_a - floor) / rate`` of the motion further, or further by :func:`second_order`. The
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
    kin0 = kinematics(arm, q0, dq)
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
        lo = second_order(arm, kin0, acc, (c, obs_r, vc), pairs, state, floor, 0.0)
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
                kin = kinematics(arm, q0 + u_a * dq, dq)
                lo = second_order(arm, kin, acc, sph, pairs, state, floor, u_a)
            top -= 1
            if top < 0 or not _proved(state, u_a, stack_d[top], stack_u[top]):
                break
        arg = arg_b
    return True, best, checked

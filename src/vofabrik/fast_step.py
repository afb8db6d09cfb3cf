"""The planner's usual step in one compiled call.

Most steps of a run in a static scene go the same way: the near spheres come from the superset kept
across steps (:mod:`vofabrik.near`, made anew when stale), the chain is not straight, the tip's
first admissible velocity (:func:`vofabrik.tip_vo.first_velocity`) is taken at full length, the
first IK variant (no tip weight, no relaxation, started from the step's start or, while the chain
retracts along the line it was straight on, from the warm start's scaled bend) finds a
configuration, and its motion passes the check against those near spheres. :func:`first_try` does
exactly that, with the same kernels on the same arrays and the same scalar arithmetic as the
planner's Python code (:meth:`vofabrik.planner._Run._solve_step`), so its result is that code's
result, bit for bit; it only saves the interpreter's work between the kernels. Wherever the step
leaves that path it returns :data:`LEAVE` and the planner computes the step as before, from its
start, except the first IK try when that has been solved here: the planner takes its result
(the same solve) instead of solving it again.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik import motion_check, safety, tip_vo, vo
from vofabrik.kernel import kernel
from vofabrik.near import capsule_segments, filter_superset
from vofabrik.robot.kinematics import points
from vofabrik.seed import _straight_line, on_line, warm_guess

#: :func:`first_try`'s outcomes: the step moved; the step left the usual path.
MOVED = 0
LEAVE = 1


@njit(cache=True, inline="always")
def norm3(x: np.ndarray) -> float:
    """``|x|`` of a 3-vector, as ``sqrt((x0² + x1²) + x2²)`` (the planner's ``_norm``)."""
    return np.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])


@kernel
def goal_berth(goal, centers, radii, hard, berth):
    """``min(berth, max(0, room))``, the goal's room being its distance to the nearest sphere's
    surface less ``hard`` (the tip's radius and the margin) [m]; ``berth`` without spheres."""
    if radii.shape[0] == 0:
        return berth
    room = np.inf
    for i in range(radii.shape[0]):
        d0, d1, d2 = centers[i, 0] - goal[0], centers[i, 1] - goal[1], centers[i, 2] - goal[2]
        room = min(room, np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - radii[i])
    return min(berth, max(0.0, room - hard))


@njit(cache=True)
def first_try(
    origins,
    axes,
    lower,
    upper,
    rate,
    cap_frame,
    cap_a,
    cap_b,
    cap_r,
    item_start,
    item_kind,
    item_vec,
    item_len,
    item_rho,
    extent,
    cover_start,
    cover_local,
    cover_r,
    link_r,
    reach,
    centers,
    radii,
    velocities,
    directions,
    speeds,
    params,
    iter_params,
    q,
    goal,
    t,
    have_cache,
    direct,
    ref_a,
    ref_b,
    superset,
    grid_geo,
    grid_start,
    grid_items,
    grid_cell,
    static_r_max,
    moving,
    warm,
    q_prev,
    q_line,
    line_base,
    line_u,
    line_length,
):
    """The step from ``q`` at time ``t`` towards ``goal`` along the usual path.

    ``params``: the planner's scalars, ``(time step, max speed, margin, berth, tip step, tip gap,
    tip radius, IK inflation, need, resolution, NEAR, near pad, step tolerance, rest, the first
    variant's tip weight, the first step fraction, the warm start's ratio)`` [s, m/s, m, ...];
    ``iter_params``: ``(IK iterations, pull window)``. ``ref_a, ref_b, superset``: the near
    cache (:class:`vofabrik.planner._NearCache`), if ``have_cache``; with ``direct`` (and no
    valid cache) the near spheres are queried directly from the grid
    (:meth:`vofabrik.planner._Run.direct_near`); otherwise, when the cache is absent or stale,
    a new one is made from the grid (``grid_*``, ``static_r_max``, ``moving``:
    :class:`vofabrik.planner._Arrays`), as :meth:`vofabrik.planner._Run.step_near` makes it.
    ``warm``: the IK starts from the warm start of a chain retracting along the line it was
    straight on (:meth:`vofabrik.planner._Run.warm_start` without extrapolation: ``q_prev`` the
    last step's start, ``q_line`` and ``line_*`` the line), else from ``q``.

    Returns:
        ``(outcome, q_new, iterations, residual, clearance, checked, new cache?, ref_a, ref_b,
        superset, off the line?, tried?, q_try, iterations_try, found_try, target)``: with
        :data:`MOVED` the step's result (status moved); the cache to keep whenever a new one
        was made; if ``warm``, whether the tip has left the line (the warm start then forgets
        it). When the step leaves the usual path after its first IK try (``tried``), that try's
        result (configuration, iterations, found?) and its tip target [m], which are the
        planner's own first try of the step: it takes them instead of solving again.
    """
    ts, max_speed, margin, berth, tip_step, tip_gap = (
        params[0], params[1], params[2], params[3], params[4], params[5],
    )  # fmt: skip
    tip_r, inflate_ik, need, res, near_d, pad = (
        params[6], params[7], params[8], params[9], params[10], params[11],
    )  # fmt: skip
    tol, rest, tip_weight, scale = params[12], params[13], params[14], params[15]
    warm_ratio = params[16]
    valid = False
    if have_cache:
        near, valid = filter_superset(
            origins, axes, cap_frame, cap_a, cap_b, cap_r, q, centers, radii, near_d,
            ref_a, ref_b, superset, pad,
        )  # fmt: skip
    made = not valid and not direct
    if not valid:
        # the spheres changed (direct): queried at NEAR, no superset kept (_Run.direct_near);
        # otherwise a new superset at NEAR + pad, filtered as step_near does
        found = safety.near_spheres_grid(
            origins, axes, cap_frame, cap_a, cap_b, cap_r, q, centers, radii, velocities, t,
            params[0], near_d if direct else near_d + pad, grid_geo, grid_start, grid_items,
            grid_cell, static_r_max, moving,
        )  # fmt: skip
        near = found
    if made:
        ref_a, ref_b = capsule_segments(origins, axes, cap_frame, cap_a, cap_b, q)
        superset = found
        near = filter_superset(
            origins, axes, cap_frame, cap_a, cap_b, cap_r, q, centers, radii, near_d,
            ref_a, ref_b, superset, pad,
        )[0]  # fmt: skip
    none = (LEAVE, q, 0, 0.0, 0.0, 0, made, ref_a, ref_b, superset, False, False, q, 0, False, q)
    oc, orr, ov = safety.gather_spheres(near, centers, radii, velocities)
    lo = np.maximum(lower, q - rate)
    hi = np.minimum(upper, q + rate)
    pts = points(origins, axes, q)
    straight = _straight_line(pts)[0]
    if straight:
        return none  # the straight chain's seeded IK
    n = axes.shape[0]
    tip = pts[n].copy()
    gap = goal - tip
    dist = norm3(gap)
    if dist == 0.0:
        return none
    speed = min(max_speed, dist / ts)
    v_pref = gap / dist * speed
    if dist <= berth + tip_step:  # near the goal: its berth (see _Run.goal_berth)
        if 2.0 * berth + tip_step + (tip_r + margin) <= near_d:
            berth = goal_berth(goal, oc, orr, tip_r + margin, berth)
        else:
            berth = goal_berth(goal, centers, radii, tip_r + margin, berth)
    inflate = tip_r + margin + berth
    if speed * ts + inflate + tip_gap <= near_d:
        first = tip_vo.first_velocity(tip, v_pref, directions, speeds, oc, ov, orr, inflate, ts)
    else:
        first = tip_vo.first_velocity(
            tip, v_pref, directions, speeds, centers, velocities, radii, inflate, ts
        )
    if first.shape[0] == 0:
        return none
    v = first[0].copy()
    target = tip + v * ts * scale
    q_init, off_line = q, False
    if warm:  # as _Run.warm_start: a tip off the line ends the retraction's warm start
        off_line = not on_line(line_base, line_u, line_length, tip)
        if not off_line:
            q_init = warm_guess(
                origins, axes, q_prev, q, lo, hi, tip, target, warm_ratio, False,
                q_line, line_base, line_u, line_length,
            )  # fmt: skip
    q_new, it, _, found = vo.vo_solve(
        origins, axes, lo, hi, q, q_init, target, tol, iter_params[0], iter_params[1],
        tip_weight, rest, item_start, item_kind, item_vec, item_len, item_rho, extent, oc, orr,
        cover_start, cover_local, cover_r, inflate_ik, link_r,
    )  # fmt: skip
    # from here on a step that leaves the usual path hands its first IK try to the planner
    tried = (LEAVE, q, 0, 0.0, 0.0, 0, made, ref_a, ref_b, superset, off_line, True, q_new, it,
             found, target)  # fmt: skip
    if not found:
        return tried
    new_tip = points(origins, axes, q_new)[n].copy()
    resid = norm3(new_tip - target)
    step_len = norm3(v) * ts * scale
    if norm3(new_tip - tip) > tip_step:
        return tried
    progress = dist - norm3(goal - new_tip)
    if progress < 0.1 * step_len and resid > 0.5 * step_len:
        return tried
    # the motion check against the near spheres (static), as _Run.motion decides it
    reuse = motion_check.motion_reach(
        origins, axes, cap_frame, cap_a, cap_b, cap_r, q, q_new, reach, need, res, near_d, True
    )[1]
    if not reuse:
        return tried
    # _Run.motion first checks the end alone against every near sphere (a cheap rejection);
    # its verdict is the motion check's own at the end (each capsule's list holds every sphere
    # that can come within `need` of it there), and passing it adds nothing to the figures
    ok, d, checked = motion_check.motion_clearance(
        origins, axes, cap_frame, cap_a, cap_b, cap_r, q, q_new, t, t + ts,
        oc, orr, ov, res, need, margin,
    )  # fmt: skip
    if not ok:
        return tried
    return (MOVED, q_new, it, resid, d, checked, made, ref_a, ref_b, superset, off_line, True,
            q_new, it, found, target)  # fmt: skip

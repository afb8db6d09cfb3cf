"""The VO-FABRIK IK phase (the paper's Algorithm 1), compiled.

FABRIK iterations in which each forward pass places the joints base to tip, and each joint takes
the admissible angle closest to the one FABRIK wants. A joint's admissible set is its range for
the step (limits ∩ rate bound) minus the forbidden intervals of its child link against every
obstacle sphere in reach and every sphere covering an already placed, non-adjacent link
(:mod:`vofabrik.geometry.intervals`), and the angle is chosen inside the connected free piece that
holds the joint's angle at the start of the step, so the link does not sweep through an obstacle
on its way. A pass in which every joint found its piece ends in a configuration that is inside the
range and clear by construction (for the sphere covers); the caller still checks it and the
motion to it.

Only the spheres that the link and its child's covers can reach while the joint stays within its
range are tested (:func:`_near_body`): an interval that misses the range changes no free piece,
so the passes are those of a test of every sphere, bit for bit (``tests/test_vo_culling.py``).
The per-joint helpers are compiled into the pass (``inline="always"``): a call passes each array
argument by value, several machine words apiece, which costs more than the helpers' arithmetic.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.geometry.intervals import (
    RANGE_GAP,
    free_piece_into,
    interval_in_range,
    point_interval_in_range,
    segment_interval_in_range,
)
from vofabrik.ik.fabrik import best_angle, joint_pulls, node_lengths, place_chain, place_joint_into
from vofabrik.robot.kinematics import compose

#: Angular padding of every forbidden interval [rad].
PAD = 1e-9
#: The lookahead's arc test (:func:`_grand_pairs`) and the swept reach of :func:`_near_body`
#: serve joint ranges whose half width is under this [rad] (short of a half turn); wider ones
#: take every sphere within reach of any angle, as the exact tests do.
ARC_HW = 3.0
#: The arc test's margin, relative to ``|w|² + |d|² + (ρ + r)²`` [m²]: above the rounding of
#: its terms and of the exact test's (the radial distances, from square roots of differences,
#: are off by at most ~4e-8 |d| and |w|), so a pair it drops is one the exact test drops.
ARC_SLACK = 1e-6
#: Absolute margin [m] of the reach tests of :func:`_near_body`, far above their rounding.
BODY_SLACK = 1e-9
#: The IK stops when a blocked pass moves no joint farther than this after a blocked pass
#: [rad] (see :func:`_iterate`).
STILL = 1e-9


@njit(cache=True, inline="always")
def _rot(M: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """``out = M[:3, :3] @ v`` for a 3-vector, without temporaries."""
    for r in range(3):
        out[r] = M[r, 0] * v[0] + M[r, 1] * v[1] + M[r, 2] * v[2]


@njit(cache=True, inline="always")
def place_covers(
    F: np.ndarray, f: int, cover_start: np.ndarray, cover_local: np.ndarray, out: np.ndarray
) -> None:
    fr = F[f]
    for i in range(cover_start[f], cover_start[f + 1]):
        x = cover_local[i]
        for r in range(3):
            out[i, r] = fr[r, 0] * x[0] + fr[r, 1] * x[1] + fr[r, 2] * x[2] + fr[r, 3]


@njit(cache=True, inline="always")
def _joint_intervals_rng(
    T: np.ndarray,
    axis_local: np.ndarray,
    f: int,
    item_start: np.ndarray,
    item_kind: np.ndarray,
    item_vec: np.ndarray,
    item_len: np.ndarray,
    item_rho: np.ndarray,
    extent: float,
    obs_c: np.ndarray,
    obs_r: np.ndarray,
    cover_start: np.ndarray,
    cover_world: np.ndarray,
    cover_r: np.ndarray,
    cover_check: np.ndarray,
    inflate: float,
    phis: np.ndarray,
    deltas: np.ndarray,
    cand: np.ndarray,
    n_cand: int,
    buf: np.ndarray,
    rng: np.ndarray,
) -> int:
    """Forbidden intervals of frame ``f``'s link rotating about joint frame ``T``; returns count.

    Only the obstacle spheres ``cand[:n_cand]`` (those near the pivot) are considered, and of
    the placed covers of frames ``0 .. f - 2`` those that ``cover_check[item, cover]`` marks
    (:attr:`vofabrik.robot.collision_model.CollisionModel.cover_check`); ``buf`` is scratch
    space ``(8, 3)``. ``rng = (cos m, sin m, hw)`` of the joint's range
    ``[m - hw, m + hw]``: intervals that miss it are left out (see
    :func:`vofabrik.geometry.intervals.point_interval_in_range`).
    """
    cm, sm, hw = rng[0], rng[1], rng[2]
    p = buf[0]
    a = buf[1]
    v = buf[2]
    x = buf[3]
    for r in range(3):
        p[r] = T[r, 3]
    _rot(T, axis_local, a)
    m = 0
    last_placed = cover_start[f - 1]  # covers of frames 0 .. f-2 (non-adjacent, placed)
    for it in range(item_start[f], item_start[f + 1]):
        _rot(T, item_vec[it], v)
        rho = item_rho[it] + inflate
        seg = item_kind[it] == 1
        for r in range(3):
            x[r] = p[r] + v[r]
        for ci in range(n_cand):
            i = cand[ci]
            c = obs_c[i]
            dx, dy, dz = c[0] - p[0], c[1] - p[1], c[2] - p[2]
            lim = extent + obs_r[i] + inflate
            if dx * dx + dy * dy + dz * dz > lim * lim:
                continue
            if seg:
                ph, dl = segment_interval_in_range(
                    p, a, v, item_len[it], rho, c, obs_r[i], cm, sm, hw
                )
            else:
                ph, dl = point_interval_in_range(p, a, x, rho, c, obs_r[i], cm, sm, hw)
            if dl >= 0.0:
                phis[m] = ph
                deltas[m] = dl
                m += 1
        for i in range(last_placed):
            if not cover_check[it, i]:
                continue  # an allowed collision
            c = cover_world[i]
            dx, dy, dz = c[0] - p[0], c[1] - p[1], c[2] - p[2]
            lim = extent + cover_r[i] + inflate
            if dx * dx + dy * dy + dz * dz > lim * lim:
                continue
            if seg:
                ph, dl = segment_interval_in_range(
                    p, a, v, item_len[it], rho, c, cover_r[i], cm, sm, hw
                )
            else:
                ph, dl = point_interval_in_range(p, a, x, rho, c, cover_r[i], cm, sm, hw)
            if dl >= 0.0:
                phis[m] = ph
                deltas[m] = dl
                m += 1
    return m


@njit(cache=True, inline="always")
def _turned(
    a: np.ndarray, cm: float, sm: float, w0: float, w1: float, w2: float
) -> tuple[float, float, float]:
    """``w`` turned about the unit axis ``a`` by the angle of cosine ``cm``, sine ``sm``
    (Rodrigues' formula)."""
    ac = (a[0] * w0 + a[1] * w1 + a[2] * w2) * (1.0 - cm)
    return (
        w0 * cm + (a[1] * w2 - a[2] * w1) * sm + a[0] * ac,
        w1 * cm + (a[2] * w0 - a[0] * w2) * sm + a[1] * ac,
        w2 * cm + (a[0] * w1 - a[1] * w0) * sm + a[2] * ac,
    )


@njit(cache=True, inline="always")
def _grand_covers(
    T: np.ndarray,
    axis_local: np.ndarray,
    F_child: np.ndarray,
    F_grand: np.ndarray,
    g: int,
    cover_start: np.ndarray,
    cover_local: np.ndarray,
    cover_r: np.ndarray,
    inflate: float,
    buf: np.ndarray,
    la: np.ndarray,
) -> tuple[float, float, float, float, float]:
    """The covers of the grandchild (frame ``g``) as joint ``T``'s child carries them at its
    angle 0, the grandchild held at its current angle: ``la`` rows ``(x, y, z, h, ρ⊥)``, the
    centre [m] and its axial and radial coordinates about the joint's axis; ``buf[4]``,
    ``buf[5]`` get the pivot and the axis. Returns the box of those coordinates and the largest
    inflated radius, ``(h_lo, h_hi, r_lo, r_hi, rho_max)``."""
    p = buf[4]
    a = buf[5]
    xw = buf[6]
    loc = buf[7]
    x = buf[3]
    for r in range(3):
        p[r] = T[r, 3]
    _rot(T, axis_local, a)
    g0 = cover_start[g]
    h_lo, h_hi, r_lo, r_hi, rho_max = np.inf, -np.inf, np.inf, -np.inf, 0.0
    for i in range(g0, cover_start[g + 1]):
        _rot(F_grand, cover_local[i], xw)  # now, in the base frame
        for r in range(3):
            xw[r] += F_grand[r, 3] - F_child[r, 3]
        for r in range(3):  # in the child's frame
            loc[r] = F_child[0, r] * xw[0] + F_child[1, r] * xw[1] + F_child[2, r] * xw[2]
        _rot(T, loc, x)  # at joint angle 0
        for r in range(3):
            x[r] += p[r]
        w0, w1, w2 = x[0] - p[0], x[1] - p[1], x[2] - p[2]
        hx = a[0] * w0 + a[1] * w1 + a[2] * w2
        rx = np.sqrt(max(0.0, w0 * w0 + w1 * w1 + w2 * w2 - hx * hx))
        row = la[i - g0]
        row[0], row[1], row[2], row[3], row[4] = x[0], x[1], x[2], hx, rx
        h_lo, h_hi = min(h_lo, hx), max(h_hi, hx)
        r_lo, r_hi = min(r_lo, rx), max(r_hi, rx)
        rho_max = max(rho_max, cover_r[i] + inflate)
    return h_lo, h_hi, r_lo, r_hi, rho_max


@njit(cache=True, inline="always")
def _sphere_row(
    obs_c: np.ndarray, obs_r: np.ndarray, k: int, p: np.ndarray, a: np.ndarray, row: np.ndarray
) -> None:
    """The terms of sphere ``k`` that no cover changes, into ``row`` ``(7,)``: its offset ``d``
    from the pivot ``p``, ``a · d``, ``|d|²``, its distance from the axis and its radius."""
    c = obs_c[k]
    d0, d1, d2 = c[0] - p[0], c[1] - p[1], c[2] - p[2]
    h = a[0] * d0 + a[1] * d1 + a[2] * d2
    dd = d0 * d0 + d1 * d1 + d2 * d2
    row[0], row[1], row[2], row[3], row[4] = d0, d1, d2, h, dd
    row[5] = np.sqrt(max(0.0, dd - h * h))
    row[6] = obs_r[k]


@njit(cache=True, inline="always")
def _grand_pairs(
    g0: int,
    g1: int,
    cover_r: np.ndarray,
    inflate: float,
    la: np.ndarray,
    rows: np.ndarray,
    n_rows: int,
    buf: np.ndarray,
    rng: np.ndarray,
    phis: np.ndarray,
    deltas: np.ndarray,
    m: int,
) -> int:
    """The intervals of covers ``g0:g1`` (``la``, from :func:`_grand_covers`, which also left
    the pivot and axis in ``buf[4]``, ``buf[5]``) against the spheres of ``rows[:n_rows]``
    (:func:`_sphere_row`), appended from ``m``; returns the new count. ``rng`` as in
    :func:`_joint_intervals_rng`.

    The intervals are :func:`vofabrik.geometry.intervals.point_interval_in_range`'s, its
    arithmetic split between the sphere's terms and the cover's. Before it, two tests computed
    for every pair without branches (few pairs pass them): the circle test (a cover circles the
    axis at fixed coordinates, so a sphere farther than the two radii from that circle yields no
    interval), and the arc test, :func:`vofabrik.geometry.intervals.interval_in_range`'s test
    that the interval misses the range, ``α cos m + β sin m + A (hw + RANGE_GAP) < t``, with
    ``γ`` taken from both sides (``α cos m + β sin m + γ = d · w(m)``) and ``A = |d⊥| |w⊥|`` from
    the coordinates at hand, less a margin far above their rounding (:data:`ARC_SLACK`): a pair
    it drops is one the exact test drops.
    """
    cm, sm, hw = rng[0], rng[1], rng[2]
    p = buf[4]
    a = buf[5]
    wide = not hw < ARC_HW  # the arc test holds for ranges short of a half turn
    hwg = hw + RANGE_GAP
    for i in range(g0, g1):
        row = la[i - g0]
        hx, rx = row[3], row[4]
        rho = cover_r[i] + inflate
        # the cover's terms (the same arithmetic as vofabrik.geometry.intervals._point_abt)
        w0, w1, w2 = row[0] - p[0], row[1] - p[1], row[2] - p[2]
        aw = a[0] * w0 + a[1] * w1 + a[2] * w2
        cx = a[1] * w2 - a[2] * w1
        cy = a[2] * w0 - a[0] * w2
        cz = a[0] * w1 - a[1] * w0
        ww = w0 * w0 + w1 * w1 + w2 * w2
        m0, m1, m2 = _turned(a, cm, sm, w0, w1, w2)  # at the range's middle
        for s in range(n_rows):
            dv = rows[s]
            d0, d1, d2, rk = dv[0], dv[1], dv[2], dv[6]
            lim = rk + rho
            dh = dv[3] - hx
            dr = dv[5] - rx
            rr = rho + rk
            t0 = 0.5 * (ww + dv[4] - rr * rr)
            near = d0 * m0 + d1 * m1 + d2 * m2 + dv[5] * rx * hwg
            circle = dh * dh + dr * dr <= lim * lim
            in_arc = near >= t0 - ARC_SLACK * (ww + dv[4] + rr * rr)
            if not (circle & (in_arc | wide)):
                continue
            gamma = dv[3] * aw
            alpha = d0 * w0 + d1 * w1 + d2 * w2 - gamma
            beta = d0 * cx + d1 * cy + d2 * cz
            t = t0 - gamma
            ph, dl = interval_in_range(alpha, beta, t, cm, sm, hw)
            if dl >= 0.0:
                phis[m] = ph
                deltas[m] = dl
                m += 1
    return m


#: ``(cos m, sin m, hw)`` of an unbounded range: no interval is left out.
_ANY_RANGE = np.array([1.0, 0.0, np.inf])


@kernel
def joint_intervals(
    T,
    axis_local,
    f,
    item_start,
    item_kind,
    item_vec,
    item_len,
    item_rho,
    extent,
    obs_c,
    obs_r,
    cover_start,
    cover_world,
    cover_r,
    cover_check,
    inflate,
    phis,
    deltas,
    cand,
    n_cand,
    buf,
) -> int:
    """:func:`_joint_intervals_rng` keeping every interval (for :mod:`vofabrik.ik.vo_orient`)."""
    return _joint_intervals_rng(
        T,
        axis_local,
        f,
        item_start,
        item_kind,
        item_vec,
        item_len,
        item_rho,
        extent,
        obs_c,
        obs_r,
        cover_start,
        cover_world,
        cover_r,
        cover_check,
        inflate,
        phis,
        deltas,
        cand,
        n_cand,
        buf,
        _ANY_RANGE,
    )


@njit(cache=True)
def lookahead_intervals(
    T,
    axis_local,
    F_child,
    F_grand,
    g,
    cover_start,
    cover_local,
    cover_r,
    obs_c,
    obs_r,
    inflate,
    phis,
    deltas,
    m,
    cand,
    n_cand,
    buf,
) -> int:
    """Add the intervals of the grandchild link (frame ``g``), held at its current angle, against
    the spheres ``cand[:n_cand]``, keeping every interval (for :mod:`vofabrik.ik.vo_orient`; the
    forward pass of this module takes only the spheres its range can reach, see
    :func:`_near_body`); returns the new count.

    The spheres covering frame ``g`` ride rigidly on joint ``j``'s child as they do now. This is
    a soft constraint (the next joint could still turn them clear): the caller drops it when
    it leaves no free angle. Only the candidates near the box of the covers' axial and radial
    coordinates get a row (:func:`_sphere_row`); the others fail every cover's circle test.
    """
    if n_cand == 0:
        return m  # no obstacle in reach: no interval to add (the covers need not be placed)
    la = np.empty((cover_start[g + 1] - cover_start[g], 5))
    rows = np.empty((n_cand, 7))
    h_lo, h_hi, r_lo, r_hi, rho_max = _grand_covers(
        T, axis_local, F_child, F_grand, g, cover_start, cover_local, cover_r, inflate, buf, la
    )
    p = buf[4]
    a = buf[5]
    n_rows = 0
    for ck in range(n_cand):
        row = rows[n_rows]
        _sphere_row(obs_c, obs_r, cand[ck], p, a, row)
        lim = row[6] + rho_max + 1e-9
        dh = max(0.0, h_lo - row[3], row[3] - h_hi)
        dr = max(0.0, r_lo - row[5], row[5] - r_hi)
        n_rows += dh * dh + dr * dr <= lim * lim  # kept or overwritten, without a branch
    return _grand_pairs(
        cover_start[g], cover_start[g + 1], cover_r, inflate, la, rows, n_rows, buf, _ANY_RANGE,
        phis, deltas, m,
    )  # fmt: skip


@njit(cache=True, inline="always")
def _reach_test(xs, ys, zs, rs, n, a0, a1, a2, u0, u1, u2, reach, hit, first) -> None:
    """``hit[k]`` (or'ed in unless ``first``): sphere ``k`` of the rows ``xs, ys, zs, rs``
    ``(n,)`` comes within ``reach`` [m] of the segment from ``a`` along ``u``; one loop without
    branches, in vector registers."""
    uu = u0 * u0 + u1 * u1 + u2 * u2
    inv = 1.0 / uu if uu > 0.0 else 0.0
    for k in range(n):
        e0, e1, e2 = xs[k] - a0, ys[k] - a1, zs[k] - a2
        t = min(1.0, max(0.0, (e0 * u0 + e1 * u1 + e2 * u2) * inv))
        o0, o1, o2 = e0 - t * u0, e1 - t * u1, e2 - t * u2
        lim = reach + rs[k]
        ok = np.uint8(o0 * o0 + o1 * o1 + o2 * o2 <= lim * lim)
        hit[k] = ok if first else hit[k] | ok


@njit(cache=True, inline="always")
def _bounding_capsule(pts: np.ndarray, i0: int, i1: int, seg: np.ndarray) -> None:
    """Into ``seg`` ``(7,)``: a capsule (from, along, reach) holding the balls ``pts[i0:i1]``
    (centre, reach), from the first centre to the last."""
    a0, a1, a2 = pts[i0, 0], pts[i0, 1], pts[i0, 2]
    u0, u1, u2 = pts[i1 - 1, 0] - a0, pts[i1 - 1, 1] - a1, pts[i1 - 1, 2] - a2
    uu = u0 * u0 + u1 * u1 + u2 * u2
    inv = 1.0 / uu if uu > 0.0 else 0.0
    reach = 0.0
    for i in range(i0, i1):
        e0, e1, e2 = pts[i, 0] - a0, pts[i, 1] - a1, pts[i, 2] - a2
        t = min(1.0, max(0.0, (e0 * u0 + e1 * u1 + e2 * u2) * inv))
        o0, o1, o2 = e0 - t * u0, e1 - t * u1, e2 - t * u2
        reach = max(reach, np.sqrt(o0 * o0 + o1 * o1 + o2 * o2) + pts[i, 3])
    seg[0], seg[1], seg[2], seg[3], seg[4], seg[5] = a0, a1, a2, u0, u1, u2
    seg[6] = reach + BODY_SLACK


@njit(cache=True, inline="always")
def _near_body(
    T: np.ndarray,
    a: np.ndarray,
    f: int,
    grand: bool,
    item_start: np.ndarray,
    item_kind: np.ndarray,
    item_vec: np.ndarray,
    item_len: np.ndarray,
    item_rho: np.ndarray,
    span: float,
    cover_start: np.ndarray,
    cover_r: np.ndarray,
    inflate: float,
    obs_c: np.ndarray,
    obs_r: np.ndarray,
    rng: np.ndarray,
    sc,
) -> tuple[int, int]:
    """The spheres that frame ``f``'s link (into ``sc.cand``) and its child's covers (into
    ``sc.rows``, by :func:`_sphere_row`) can touch while joint ``T`` (axis ``a``) turns within
    its range; returns their counts.

    A point at ``ρ⊥`` from the axis moves at most ``2 ρ⊥ sin((hw + RANGE_GAP) / 2)`` from where
    it is at the range's middle while the joint stays within ``RANGE_GAP`` of the range, so a
    sphere farther than that plus the radii from every piece placed at the middle (the link's
    segments and spheres, the covers of ``sc.la`` from :func:`_grand_covers`) yields no interval
    that meets the range, and :func:`vofabrik.geometry.intervals.free_piece_into` would drop
    any it got. The link's segments are tested as they are, its spheres and the covers each
    within one capsule that holds them; the spheres come from the slab of ``x`` those reach
    (``sc.xs`` ascending), tested in loops without branches over coordinate rows. With a range
    of half a turn or more, every sphere within ``span`` of the pivot is taken for both.
    """
    cm, sm, hw = rng[0], rng[1], rng[2]
    seg = sc.seg  # the capsules of the link; the last row, the covers'
    pts = sc.pts
    n_seg = 0
    n_pts = 0
    covers = seg.shape[0] - 1
    if hw < ARC_HW:
        sweep = rng[3]
        v = sc.buf[2]
        for it in range(item_start[f], item_start[f + 1]):
            _rot(T, item_vec[it], v)
            m0, m1, m2 = _turned(a, cm, sm, v[0], v[1], v[2])
            rho = item_rho[it] + inflate
            if item_kind[it] == 1:  # a segment from the pivot, of unit direction v
                L = item_len[it]
                row = seg[n_seg]
                row[0], row[1], row[2] = T[0, 3], T[1, 3], T[2, 3]
                row[3], row[4], row[5] = m0 * L, m1 * L, m2 * L
                row[6] = rho + L * sweep + BODY_SLACK
                n_seg += 1
            else:  # a sphere at v from the pivot
                av = a[0] * v[0] + a[1] * v[1] + a[2] * v[2]
                off = np.sqrt(max(0.0, v[0] * v[0] + v[1] * v[1] + v[2] * v[2] - av * av))
                row = pts[n_pts]
                row[0], row[1], row[2] = T[0, 3] + m0, T[1, 3] + m1, T[2, 3] + m2
                row[3] = rho + off * sweep
                n_pts += 1
        if n_pts > 0:
            _bounding_capsule(pts, 0, n_pts, seg[n_seg])
            n_seg += 1
        if grand:
            g0 = cover_start[f + 1]
            for i in range(g0, cover_start[f + 2]):
                la = sc.la[i - g0]
                m0, m1, m2 = _turned(a, cm, sm, la[0] - T[0, 3], la[1] - T[1, 3], la[2] - T[2, 3])
                row = pts[n_pts + i - g0]
                row[0], row[1], row[2] = T[0, 3] + m0, T[1, 3] + m1, T[2, 3] + m2
                row[3] = cover_r[i] + inflate + la[4] * sweep
            if cover_start[f + 2] > g0:
                _bounding_capsule(pts, n_pts, n_pts + cover_start[f + 2] - g0, seg[covers])
            else:
                grand = False
    else:
        for row in (seg[0], seg[covers]):
            row[0], row[1], row[2], row[3], row[4], row[5] = T[0, 3], T[1, 3], T[2, 3], 0, 0, 0
            row[6] = span
        n_seg = 1
    # the slab of x within reach of any capsule
    x_lo, x_hi = np.inf, -np.inf
    for s in range(seg.shape[0]):
        if s < n_seg or (s == covers and grand):
            row = seg[s]
            x_lo = min(x_lo, min(row[0], row[0] + row[3]) - row[6])
            x_hi = max(x_hi, max(row[0], row[0] + row[3]) + row[6])
    k0 = np.searchsorted(sc.xs, x_lo - sc.r_max - 1e-9)
    k1 = max(k0, np.searchsorted(sc.xs, x_hi + sc.r_max + 1e-9, side="right"))
    n = k1 - k0
    xs, ys, zs, rs = sc.xs[k0:k1], sc.ys[k0:k1], sc.zs[k0:k1], sc.rs[k0:k1]
    hit_a, hit_b, by_x = sc.hit_a, sc.hit_b, sc.by_x[k0:k1]
    for s in range(n_seg):
        row = seg[s]
        _reach_test(
            xs, ys, zs, rs, n, row[0], row[1], row[2], row[3], row[4], row[5], row[6], hit_a,
            s == 0,
        )  # fmt: skip
    if n_seg == 0:
        for k in range(n):
            hit_a[k] = 0
    if grand:
        row = seg[covers]
        _reach_test(
            xs, ys, zs, rs, n, row[0], row[1], row[2], row[3], row[4], row[5], row[6], hit_b,
            True,
        )  # fmt: skip
    else:
        for k in range(n):
            hit_b[k] = 0
    cand, picked = sc.cand, sc.picked
    n_a = 0
    n_b = 0
    for k in range(n):  # gathered without branches
        i = by_x[k]
        cand[n_a] = i
        n_a += hit_a[k]
        picked[n_b] = i
        n_b += hit_b[k]
    p = sc.buf[4]
    for r in range(3):
        p[r] = T[r, 3]
    for s in range(n_b):
        _sphere_row(obs_c, obs_r, picked[s], p, a, sc.rows[s])
    return n_a, n_b


class _Scratch(NamedTuple):
    """Work arrays of the forward passes, allocated once per solve."""

    T: np.ndarray  # (4, 4)
    R: np.ndarray  # (3, 3)
    cand: np.ndarray  # (obstacles,) int64: the spheres the link can touch
    picked: np.ndarray  # (obstacles,) int64: the spheres its child's covers can touch
    rows: np.ndarray  # (obstacles, 7): their terms (_sphere_row)
    ax: np.ndarray  # (3,)
    buf: np.ndarray  # (8, 3)
    rng: np.ndarray  # (joints, 4): each range's (cos, sin) of its middle, half width, sweep
    starts: np.ndarray  # (3 * intervals + 1,)
    ends: np.ndarray  # (3 * intervals + 1,)
    la: np.ndarray  # (covers of a frame, 5)
    seg: np.ndarray  # (items of a frame + 2, 7): capsules of the link and its child's covers
    pts: np.ndarray  # (items + covers of a frame, 4): the link's spheres and those covers
    by_x: np.ndarray  # (obstacles,) int64: the obstacles ordered by their centre's x
    xs: np.ndarray  # (obstacles,): their x, ascending
    ys: np.ndarray  # (obstacles,): their y, in that order
    zs: np.ndarray  # (obstacles,): their z
    rs: np.ndarray  # (obstacles,): their radii
    hit_a: np.ndarray  # (obstacles,) uint8, in that order
    hit_b: np.ndarray  # (obstacles,) uint8
    r_max: float  # the largest obstacle radius [m]


@njit(cache=True)
def _scratch(
    obs_c: np.ndarray,
    obs_r: np.ndarray,
    n_intervals: int,
    item_start: np.ndarray,
    cover_start: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> _Scratch:
    n_obs = obs_c.shape[0]
    rng = np.empty((lo.shape[0], 4))
    for j in range(lo.shape[0]):  # the joints' ranges [lo, hi] for the interval tests
        mid = 0.5 * (lo[j] + hi[j])
        rng[j, 0] = np.cos(mid)
        rng[j, 1] = np.sin(mid)
        rng[j, 2] = 0.5 * (hi[j] - lo[j])
        # how far the range can move a point, per metre from the axis (see _near_body)
        rng[j, 3] = 2.0 * np.sin(0.5 * (rng[j, 2] + RANGE_GAP)) if rng[j, 2] < ARC_HW else 2.0
    by_x = np.argsort(obs_c[:, 0], kind="mergesort")
    xs = np.empty(n_obs)
    ys = np.empty(n_obs)
    zs = np.empty(n_obs)
    rs = np.empty(n_obs)
    r_max = 0.0
    for k in range(n_obs):
        i = by_x[k]
        xs[k], ys[k], zs[k], rs[k] = obs_c[i, 0], obs_c[i, 1], obs_c[i, 2], obs_r[i]
        r_max = max(r_max, obs_r[k])
    max_covers = 0
    for f in range(cover_start.shape[0] - 1):
        max_covers = max(max_covers, cover_start[f + 1] - cover_start[f])
    max_items = 0
    for f in range(item_start.shape[0] - 1):
        max_items = max(max_items, item_start[f + 1] - item_start[f])
    return _Scratch(
        np.empty((4, 4)),
        np.empty((3, 3)),
        np.empty(n_obs, dtype=np.int64),
        np.empty(n_obs, dtype=np.int64),
        np.empty((n_obs, 7)),
        np.empty(3),
        np.empty((8, 3)),
        rng,
        np.empty(3 * n_intervals + 1),
        np.empty(3 * n_intervals + 1),
        np.empty((max_covers, 5)),
        np.empty((max_items + 2, 7)),
        np.empty((max_items + max_covers, 4)),
        by_x,
        xs,
        ys,
        zs,
        rs,
        np.zeros(n_obs, dtype=np.uint8),
        np.zeros(n_obs, dtype=np.uint8),
        r_max,
    )


@njit(cache=True)
def vo_forward_pass(
    origins,
    axes,
    lo,
    hi,
    q_ref,
    q,
    b,
    F,
    p,
    window,
    tip_weight,
    rest,
    item_start,
    item_kind,
    item_vec,
    item_len,
    item_rho,
    extent,
    obs_c,
    obs_r,
    cover_start,
    cover_local,
    cover_r,
    cover_check,
    cover_world,
    inflate,
    phis,
    deltas,
) -> tuple[int, int]:
    """One VO-FABRIK forward pass.

    Like :func:`vofabrik.ik.fabrik.forward_pass`, with each joint's angle restricted to the free
    piece of ``[lo[j], hi[j]]`` that holds ``q_ref[j]``, plus an optional pull of relative
    weight ``rest`` towards angle 0 (the straight chain; the planner leaves it at 0, as every
    weight tried made the cavity runs worse). When ``q_ref[j]`` is itself forbidden (the links
    before it moved), the nearest free piece is used instead (a *jump*: the end configuration is
    clear, the motion to it must be checked).

    Returns:
        ``(blocked, jumps)``: joints with no free angle at all, and joints that jumped.
    """
    sc = _scratch(obs_c, obs_r, phis.shape[0], item_start, cover_start, lo, hi)
    return _forward_pass(
        origins,
        axes,
        lo,
        hi,
        q_ref,
        q,
        b,
        F,
        p,
        window,
        tip_weight,
        rest,
        item_start,
        item_kind,
        item_vec,
        item_len,
        item_rho,
        extent,
        obs_c,
        obs_r,
        cover_start,
        cover_local,
        cover_r,
        cover_check,
        cover_world,
        inflate,
        phis,
        deltas,
        sc,
    )


@kernel
def _forward_pass(
    origins,
    axes,
    lo,
    hi,
    q_ref,
    q,
    b,
    F,
    p,
    window,
    tip_weight,
    rest,
    item_start,
    item_kind,
    item_vec,
    item_len,
    item_rho,
    extent,
    obs_c,
    obs_r,
    cover_start,
    cover_local,
    cover_r,
    cover_check,
    cover_world,
    inflate,
    phis,
    deltas,
    sc,
) -> tuple[int, int]:
    """The body of :func:`vo_forward_pass`, with the work arrays ``sc`` (see :func:`_scratch`)."""
    n = axes.shape[0]
    T = sc.T
    blocked = 0
    jumps = 0
    place_covers(F, 0, cover_start, cover_local, cover_world)
    ax = sc.ax
    buf = sc.buf
    starts = sc.starts
    ends = sc.ends
    cover_max = 0.0
    for i in range(cover_r.shape[0]):
        cover_max = max(cover_max, cover_r[i])
    for j in range(n):
        compose(F[j], origins[j], T)
        sa, sb = joint_pulls(T, axes[j], F[j + 1], p, b, j, window, tip_weight)
        _rot(T, axes[j], ax)
        rng = sc.rng[j]
        grand = j + 2 <= n
        if grand:  # the grandchild's covers, for the lookahead and the spheres they can touch
            _grand_covers(
                T, axes[j], F[j + 1], F[j + 2], j + 2, cover_start, cover_local, cover_r,
                inflate, buf, sc.la,
            )  # fmt: skip
        # the obstacles the link and the covers can reach from this pivot (span: with any angle)
        span = extent[j] + (extent[j + 1] if j + 1 < n else 0.0) + cover_max + inflate
        n_cand, n_rows = _near_body(
            T, ax, j + 1, grand, item_start, item_kind, item_vec, item_len, item_rho, span,
            cover_start, cover_r, inflate, obs_c, obs_r, rng, sc,
        )  # fmt: skip
        want = q[j]
        amp = np.sqrt(sa * sa + sb * sb)
        if amp > 1e-15:
            want = np.arctan2(sb, sa + rest * amp)
        count = _joint_intervals_rng(
            T,
            axes[j],
            j + 1,
            item_start,
            item_kind,
            item_vec,
            item_len,
            item_rho,
            extent[j],
            obs_c,
            obs_r,
            cover_start,
            cover_world,
            cover_r,
            cover_check,
            inflate,
            phis,
            deltas,
            sc.cand,
            n_cand,
            buf,
            rng,
        )
        ok = False
        if grand:
            more = _grand_pairs(
                cover_start[j + 2], cover_start[j + 3], cover_r, inflate, sc.la, sc.rows,
                n_rows, buf, rng, phis, deltas, count,
            )  # fmt: skip
            if more > count:
                plo, phi, ok = free_piece_into(
                    lo[j], hi[j], q_ref[j], phis, deltas, more, PAD, starts, ends
                )
        if not ok:
            plo, phi, ok = free_piece_into(
                lo[j], hi[j], q_ref[j], phis, deltas, count, PAD, starts, ends
            )
        if plo > phi:
            blocked += 1
            q[j] = best_angle(want, lo[j], hi[j], q_ref[j])
        else:
            if not ok:
                jumps += 1
            q[j] = best_angle(want, plo, phi, q_ref[j])
        for r in range(3):
            p[j, r] = T[r, 3]
        place_joint_into(T, axes[j], q[j], F[j + 1], sc.R)
        place_covers(F, j + 1, cover_start, cover_local, cover_world)
    compose(F[n], origins[n], F[n + 1])
    for r in range(3):
        p[n, r] = F[n + 1, r, 3]
    return blocked, jumps


@njit(cache=True)
def backward_pass_deflect(
    p: np.ndarray,
    target: np.ndarray,
    lengths: np.ndarray,
    link_r: np.ndarray,
    obs_c: np.ndarray,
    obs_r: np.ndarray,
    inflate: float,
    b: np.ndarray,
) -> None:
    """FABRIK backward pass whose links are pushed off the obstacle spheres.

    As the classic pass (``b[n] = target``, then each node towards its old place), but when the
    link from ``b[i + 1]`` to ``b[i]`` (radius ``link_r[i]``) would cut an inflated sphere, ``b[i]``
    swings about ``b[i + 1]`` away from the sphere's centre. The pass owns no guarantee (the
    forward pass does); it only shapes the chain so the forward pass finds clear angles.
    """
    xyz = np.ascontiguousarray(obs_c.T)
    _backward_pass(p, target, lengths, link_r, obs_c, obs_r, xyz, inflate, b, np.empty(len(obs_r)))


@kernel
def _backward_pass(
    p: np.ndarray,
    target: np.ndarray,
    lengths: np.ndarray,
    link_r: np.ndarray,
    obs_c: np.ndarray,
    obs_r: np.ndarray,
    xyz: np.ndarray,
    inflate: float,
    b: np.ndarray,
    gap: np.ndarray,
) -> None:
    """:func:`backward_pass_deflect` with the centres also as rows ``xyz`` ``(3, m)`` and scratch
    ``gap`` ``(m,)``: for each link, one loop over every sphere (without branches, so it runs
    in vector registers) finds those within its reach; only they are visited, in the same order
    and with the same arithmetic as a visit of all, so the result is the same bit for bit."""
    n = lengths.shape[0]
    m = obs_r.shape[0]
    xs, ys, zs = xyz[0], xyz[1], xyz[2]
    for r in range(3):
        b[n, r] = target[r]
    for i in range(n - 1, -1, -1):
        h0, h1, h2 = b[i + 1, 0], b[i + 1, 1], b[i + 1, 2]
        d0, d1, d2 = p[i, 0] - h0, p[i, 1] - h1, p[i, 2] - h2
        r = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        L = lengths[i]
        if r > 1e-300:
            b[i, 0] = h0 + d0 * (L / r)
            b[i, 1] = h1 + d1 * (L / r)
            b[i, 2] = h2 + d2 * (L / r)
        else:
            for r in range(3):
                b[i, r] = p[i, r]
        if L <= 0.0:
            continue
        lr = link_r[i]
        # gap[k] > 0: sphere k is out of the link's reach (the test of the loop below)
        any_in = False
        for k in range(m):
            lim = L + (lr + obs_r[k] + inflate)
            e0, e1, e2 = xs[k] - h0, ys[k] - h1, zs[k] - h2
            g = (e0 * e0 + e1 * e1 + e2 * e2) - lim * lim
            gap[k] = g
            any_in |= not (g > 0.0)
        if not any_in:
            continue
        for _ in range(2):
            moved = False
            for k in range(m):
                if gap[k] > 0.0:
                    continue
                R = lr + obs_r[k] + inflate
                e0, e1, e2 = obs_c[k, 0] - h0, obs_c[k, 1] - h1, obs_c[k, 2] - h2
                s0, s1, s2 = b[i, 0] - h0, b[i, 1] - h1, b[i, 2] - h2
                t = min(1.0, max(0.0, (e0 * s0 + e1 * s1 + e2 * s2) / (L * L)))
                o0, o1, o2 = t * s0 - e0, t * s1 - e1, t * s2 - e2  # closest point - centre
                dist = np.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
                if dist >= R or t < 1e-3 or dist < 1e-12:
                    continue
                f = (R - dist) / (dist * t)
                s0, s1, s2 = s0 + o0 * f, s1 + o1 * f, s2 + o2 * f
                g = L / np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
                b[i, 0] = h0 + s0 * g
                b[i, 1] = h1 + s1 * g
                b[i, 2] = h2 + s2 * g
                moved = True
            if not moved:
                break


@kernel
def _distance(x: np.ndarray, y: np.ndarray) -> float:
    """``|x - y|`` of two 3-vectors, summed as ``np.sum((x - y) ** 2)`` sums."""
    acc = 0.0
    for r in range(3):
        d = x[r] - y[r]
        acc += d**2
    return np.sqrt(acc)


@kernel
def _iterate(
    origins, axes, lo, hi, q_ref, q, target, tol, max_iter, stuck, window, tip_weight, rest,
    item_start, item_kind, item_vec, item_len, item_rho, extent, obs_c, obs_r,
    cover_start, cover_local, cover_r, cover_check, inflate, link_r,
    lengths, F, p, b, best_q, cover_world, phis, deltas, sc, xyz, gap, q_last,
):  # fmt: skip
    """:func:`vo_solve`'s iterations on its work arrays; returns ``(iterations, residual,
    found)`` and leaves the best safe configuration in ``best_q`` (untouched when none).

    The iterations also stop when two blocked passes in a row leave every joint within
    :data:`STILL` of where the first left it: the chain has settled against what blocks it.
    Such passes converge geometrically on a fixed point, so the next ones would repeat the same
    blocked pass (unless a joint sat within about :data:`STILL` of unblocking), and a blocked
    pass changes neither the best configuration nor its residual; only the iteration count,
    and the residual reported when nothing was found (the last pass's), differ.

    And they stop after ``stuck`` passes in a row, blocked or not, that leave the best
    configuration as it was, once there is one (ten unblocked passes that improve it by less
    than a hundredth of ``tol`` already stop them): a chain that keeps sliding along what
    blocks it, never settling and never unblocked with a better tip, would otherwise run to
    ``max_iter``. Unlike the stop above this can change a result (a later pass may still have
    improved it); ``stuck >= max_iter`` turns it off."""
    n = axes.shape[0]
    best = np.inf
    found = False
    it = 0
    since = 0
    flat = 0
    was_blocked = False
    while it < max_iter:
        it += 1
        if was_blocked:  # the stop below compares a blocked pass with the one before
            for j in range(n):
                q_last[j] = q[j]
        _backward_pass(p, target, lengths, link_r, obs_c, obs_r, xyz, inflate, b, gap)
        blocked, _ = _forward_pass(
            origins, axes, lo, hi, q_ref, q, b, F, p, window, tip_weight, rest,
            item_start, item_kind, item_vec, item_len, item_rho, extent, obs_c, obs_r,
            cover_start, cover_local, cover_r, cover_check, cover_world, inflate, phis, deltas,
            sc,
        )  # fmt: skip
        r = _distance(p[n], target)
        if found:
            flat += 1  # reset below when the pass improves the best
        if blocked > 0:
            if flat >= stuck:
                break
            if was_blocked:
                moved = 0.0
                for j in range(n):
                    moved = max(moved, abs(q[j] - q_last[j]))
                if moved <= STILL:
                    break
            was_blocked = True
        else:
            was_blocked = False
            if r < best - tol * 1e-2:
                since = 0
            else:
                since += 1
            if r < best:
                best = r
                for j in range(n):
                    best_q[j] = q[j]
                found = True
                flat = 0
            if best <= tol or since >= 10 or flat >= stuck:
                break
    if not found:
        best = _distance(p[n], target)
    return it, best, found


@njit(cache=True)
def vo_solve(
    origins,
    axes,
    lo,
    hi,
    q_ref,
    q_init,
    target,
    tol,
    max_iter,
    stuck,
    window,
    tip_weight,
    rest,
    item_start,
    item_kind,
    item_vec,
    item_len,
    item_rho,
    extent,
    obs_c,
    obs_r,
    cover_start,
    cover_local,
    cover_r,
    cover_check,
    inflate,
    link_r,
):
    """VO-FABRIK IK towards tip ``target`` within ``[lo, hi]``.

    ``q_ref`` is the configuration at the start of the step (its angles pick each joint's free
    piece); the iterations start from ``q_init`` (usually ``q_ref``; a bent seed breaks the
    symmetry of a straight chain, see :func:`vofabrik.ik.seed.straight_seed`). The passes stop at
    ``tol`` [m], at ``max_iter``, or after ``stuck`` passes in a row without a better safe
    configuration once there is one (``stuck >= max_iter``: never; see :func:`_iterate`).

    Returns:
        ``(q, iterations, residual, found)``: the best safe configuration found (``q_ref`` when
        none, with ``found`` False), the iterations run and the tip's distance to ``target`` [m].
    """
    n = axes.shape[0]
    q = q_init.copy()
    lengths = node_lengths(origins, axes)
    F, p = place_chain(origins, axes, q)
    b = np.empty((n + 1, 3))
    best_q = q_ref.copy()
    cover_world = np.empty((cover_local.shape[0], 3))
    nitems = 1
    for f in range(item_start.shape[0] - 1):
        per_frame = item_start[f + 1] - item_start[f] + cover_start[f + 1] - cover_start[f]
        nitems = max(nitems, per_frame)
    cap = 2 * nitems * (obs_c.shape[0] + cover_local.shape[0]) + 1
    phis = np.empty(cap)
    deltas = np.empty(cap)
    sc = _scratch(obs_c, obs_r, cap, item_start, cover_start, lo, hi)
    xyz = np.ascontiguousarray(obs_c.T)
    gap = np.empty(obs_r.shape[0])
    q_last = np.empty(n)
    it, best, found = _iterate(
        origins, axes, lo, hi, q_ref, q, target, tol, max_iter, stuck, window, tip_weight, rest,
        item_start, item_kind, item_vec, item_len, item_rho, extent, obs_c, obs_r,
        cover_start, cover_local, cover_r, cover_check, inflate, link_r,
        lengths, F, p, b, best_q, cover_world, phis, deltas, sc, xyz, gap, q_last,
    )  # fmt: skip
    return best_q, it, best, found

"""The obstacle culling and the work arrays of VO-FABRIK's forward passes, compiled.

Only the spheres that a link and its child's covers can reach while the joint stays within its
range are tested (:func:`near_body`): an interval that misses the range changes no free piece,
so the passes are those of a test of every sphere, bit for bit (``tests/test_vo_culling.py``).
"""

# no ``from __future__ import annotations``: the API reference resolves Scratch's field types
from typing import NamedTuple

import numpy as np
from numba import njit

from vofabrik.geometry.intervals import RANGE_GAP
from vofabrik.ik.vo_intervals import ARC_HW, rot, sphere_row, turned

#: Absolute margin [m] of the reach tests of :func:`near_body`, far above their rounding.
BODY_SLACK = 1e-9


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


# Kept whole: inlined into the pass; its parts (capsules, slab tests, gathering) share counts.
@njit(cache=True, inline="always")
def near_body(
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
    ``sc.rows``, by :func:`sphere_row`) can touch while joint ``T`` (axis ``a``) turns within
    its range; returns their counts.

    A point at ``ρ⊥`` from the axis moves at most ``2 ρ⊥ sin((hw + RANGE_GAP) / 2)`` from where
    it is at the range's middle while the joint stays within ``RANGE_GAP`` of the range, so a
    sphere farther than that plus the radii from every piece placed at the middle (the link's
    segments and spheres, the covers of ``sc.la`` from :func:`grand_covers`) yields no interval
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
            rot(T, item_vec[it], v)
            m0, m1, m2 = turned(a, cm, sm, v[0], v[1], v[2])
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
                m0, m1, m2 = turned(a, cm, sm, la[0] - T[0, 3], la[1] - T[1, 3], la[2] - T[2, 3])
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
        sphere_row(obs_c, obs_r, picked[s], p, a, sc.rows[s])
    return n_a, n_b


class Scratch(NamedTuple):
    """Work arrays of the forward passes, allocated once per solve."""

    T: np.ndarray  # (4, 4)
    R: np.ndarray  # (3, 3)
    cand: np.ndarray  # (obstacles,) int64: the spheres the link can touch
    picked: np.ndarray  # (obstacles,) int64: the spheres its child's covers can touch
    rows: np.ndarray  # (obstacles, 7): their terms (sphere_row)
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
def scratch(
    obs_c: np.ndarray,
    obs_r: np.ndarray,
    n_intervals: int,
    item_start: np.ndarray,
    cover_start: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
) -> Scratch:
    n_obs = obs_c.shape[0]
    rng = np.empty((lo.shape[0], 4))
    for j in range(lo.shape[0]):  # the joints' ranges [lo, hi] for the interval tests
        mid = 0.5 * (lo[j] + hi[j])
        rng[j, 0] = np.cos(mid)
        rng[j, 1] = np.sin(mid)
        rng[j, 2] = 0.5 * (hi[j] - lo[j])
        # how far the range can move a point, per metre from the axis (see near_body)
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
    return Scratch(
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

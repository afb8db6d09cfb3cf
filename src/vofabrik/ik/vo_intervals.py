"""The forbidden intervals of VO-FABRIK's joints, compiled.

A joint's forbidden intervals are the angles at which its child link, or the covers of the link
after it (the lookahead), meets an obstacle sphere (:mod:`vofabrik.geometry.intervals`). These
functions compute them for one joint within its range for the step; the forward passes of
:mod:`vofabrik.ik.vo` and :mod:`vofabrik.ik.vo_orient` take the free piece between them.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.geometry.intervals import (
    RANGE_GAP,
    interval_in_range,
    point_interval_in_range,
    segment_interval_in_range,
)

#: Angular padding of every forbidden interval [rad].
PAD = 1e-9

#: The lookahead's arc test (:func:`grand_pairs`) and the swept reach of
#: :func:`vofabrik.ik.vo_near.near_body` serve joint ranges whose half width is under this [rad]
#: (short of a half turn); wider ones take every sphere within reach of any angle, as the exact
#: tests do.
ARC_HW = 3.0

#: The arc test's margin, relative to ``|w|² + |d|² + (ρ + r)²`` [m²]: above the rounding of
#: its terms and of the exact test's (the radial distances, from square roots of differences,
#: are off by at most ~4e-8 |d| and |w|), so a pair it drops is one the exact test drops.
ARC_SLACK = 1e-6


@njit(cache=True, inline="always")
def rot(M: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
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


# Over 80 lines only by its 22 parameters, a line each, and docstring: the body is 52.
@njit(cache=True, inline="always")
def joint_intervals_rng(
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
    rot(T, axis_local, a)
    m = 0
    last_placed = cover_start[f - 1]  # covers of frames 0 .. f-2 (non-adjacent, placed)
    for it in range(item_start[f], item_start[f + 1]):
        rot(T, item_vec[it], v)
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
def turned(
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
def grand_covers(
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
    rot(T, axis_local, a)
    g0 = cover_start[g]
    h_lo, h_hi, r_lo, r_hi, rho_max = np.inf, -np.inf, np.inf, -np.inf, 0.0
    for i in range(g0, cover_start[g + 1]):
        rot(F_grand, cover_local[i], xw)  # now, in the base frame
        for r in range(3):
            xw[r] += F_grand[r, 3] - F_child[r, 3]
        for r in range(3):  # in the child's frame
            loc[r] = F_child[0, r] * xw[0] + F_child[1, r] * xw[1] + F_child[2, r] * xw[2]
        rot(T, loc, x)  # at joint angle 0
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
def sphere_row(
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
def grand_pairs(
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
    """The intervals of covers ``g0:g1`` (``la``, from :func:`grand_covers`, which also left
    the pivot and axis in ``buf[4]``, ``buf[5]``) against the spheres of ``rows[:n_rows]``
    (:func:`sphere_row`), appended from ``m``; returns the new count. ``rng`` as in
    :func:`joint_intervals_rng`.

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
        m0, m1, m2 = turned(a, cm, sm, w0, w1, w2)  # at the range's middle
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
    """:func:`joint_intervals_rng` keeping every interval (for :mod:`vofabrik.ik.vo_orient`)."""
    return joint_intervals_rng(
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
    :func:`vofabrik.ik.vo_near.near_body`); returns the new count.

    The spheres covering frame ``g`` ride rigidly on joint ``j``'s child as they do now. This is
    a soft constraint (the next joint could still turn them clear): the caller drops it when
    it leaves no free angle. Only the candidates near the box of the covers' axial and radial
    coordinates get a row (:func:`sphere_row`); the others fail every cover's circle test.
    """
    if n_cand == 0:
        return m  # no obstacle in reach: no interval to add (the covers need not be placed)
    la = np.empty((cover_start[g + 1] - cover_start[g], 5))
    rows = np.empty((n_cand, 7))
    h_lo, h_hi, r_lo, r_hi, rho_max = grand_covers(
        T, axis_local, F_child, F_grand, g, cover_start, cover_local, cover_r, inflate, buf, la
    )
    p = buf[4]
    a = buf[5]
    n_rows = 0
    for ck in range(n_cand):
        row = rows[n_rows]
        sphere_row(obs_c, obs_r, cand[ck], p, a, row)
        lim = row[6] + rho_max + 1e-9
        dh = max(0.0, h_lo - row[3], row[3] - h_hi)
        dr = max(0.0, r_lo - row[5], row[5] - r_hi)
        n_rows += dh * dh + dr * dr <= lim * lim  # kept or overwritten, without a branch
    return grand_pairs(
        cover_start[g], cover_start[g + 1], cover_r, inflate, la, rows, n_rows, buf, _ANY_RANGE,
        phis, deltas, m,
    )  # fmt: skip

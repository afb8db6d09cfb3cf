"""The solver's own checks of a configuration, and the sphere queries around the arm (compiled).

These use the arm's exact capsules (not the sphere covers the solver plans with) against the
obstacle spheres. The check of the motion between two configurations is
:mod:`vofabrik.safety.motion`; the independent check with FCL lives in :mod:`vofabrik.check`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.geometry.distance import point_segment, segment_segment
from vofabrik.geometry.sweep import bounding, keep_marked, mark_near, near_test, rows
from vofabrik.robot.kinematics import frames, transform_points

#: Slack on the bounding-sphere lower bound of a capsule pair's distance [m] (covers rounding).
_BOUND_SLACK = 1e-9


@njit(cache=True)
def _bounding(a: np.ndarray, b: np.ndarray, cap_r: np.ndarray) -> np.ndarray:
    """Per capsule its bounding sphere: centre and radius (half length + radius), ``(m, 4)``."""
    out = np.empty((cap_r.shape[0], 4))
    bounding_into(a, b, cap_r, out)
    return out


@kernel
def bounding_into(a: np.ndarray, b: np.ndarray, cap_r: np.ndarray, out: np.ndarray) -> None:
    """:func:`_bounding` into the caller's ``out`` ``(m, 4)`` (for kernels: they cannot
    allocate, and an array returned by a counted function would never be freed in them)."""
    m = cap_r.shape[0]
    for i in range(m):
        d0, d1, d2 = b[i, 0] - a[i, 0], b[i, 1] - a[i, 1], b[i, 2] - a[i, 2]
        out[i, 0] = 0.5 * (a[i, 0] + b[i, 0])
        out[i, 1] = 0.5 * (a[i, 1] + b[i, 1])
        out[i, 2] = 0.5 * (a[i, 2] + b[i, 2])
        out[i, 3] = 0.5 * np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) + cap_r[i]


@njit(cache=True, inline="always")
def pair_lower_bound(bs: np.ndarray, i: int, k: int) -> float:
    """A lower bound on the surface distance of capsules ``i`` and ``k`` (bounding spheres)."""
    e0, e1, e2 = bs[k, 0] - bs[i, 0], bs[k, 1] - bs[i, 1], bs[k, 2] - bs[i, 2]
    return np.sqrt(e0 * e0 + e1 * e1 + e2 * e2) - bs[i, 3] - bs[k, 3] - _BOUND_SLACK


@njit(cache=True)
def clearance(origins, axes, cap_frame, cap_a, cap_b, cap_r, self_check, q, obs_c, obs_r, limit):
    """Smallest surface distance from the arm at ``q`` to obstacles and to itself [m].

    Only the capsule pairs of ``self_check`` ``(m, m)`` bool (``Robot.self_check``: never those
    on the same or adjacent frames, nor allowed collisions) are tested against each other.
    Obstacle spheres farther than ``limit`` from a capsule's surface are skipped (the result is
    then ``min(true, limit)``).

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
    bs = _bounding(a, b, cap_r)
    for i in range(m):
        # quick bound: sphere around the capsule
        mid = 0.5 * (a[i] + b[i])
        half = 0.5 * np.sqrt(np.sum((b[i] - a[i]) ** 2))
        for k in range(obs_c.shape[0]):
            e0, e1, e2 = obs_c[k, 0] - mid[0], obs_c[k, 1] - mid[1], obs_c[k, 2] - mid[2]
            reach = half + cap_r[i] + obs_r[k] + best
            if e0 * e0 + e1 * e1 + e2 * e2 > reach * reach:
                continue
            d = point_segment(obs_c[k], a[i], b[i]) - cap_r[i] - obs_r[k]
            if d < best:
                best, kind, bi, bk = d, 0, i, k
        for k in range(i + 1, m):
            if not self_check[i, k]:
                continue
            if pair_lower_bound(bs, i, k) >= best:
                continue  # the pair cannot be closer than the best so far
            d = segment_segment(a[i], b[i], a[k], b[k]) - cap_r[i] - cap_r[k]
            if d < best:
                best, kind, bi, bk = d, 1, i, k
    return best, kind, bi, bk


@njit(cache=True)
def capsule_lists(a, b, cap_r, obs_c, obs_r, slack):
    """Per capsule ``i``, the spheres whose surface is within ``slack[i]`` of it (CSR)."""
    m = cap_r.shape[0]
    n = obs_c.shape[0]
    start = np.zeros(m + 1, dtype=np.int64)
    idx = np.empty(m * n, dtype=np.int64)
    xs, ys, zs = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        xs[k], ys[k], zs[k] = obs_c[k, 0], obs_c[k, 1], obs_c[k, 2]
    hit = np.empty(n, dtype=np.bool_)
    cand = np.empty(n, dtype=np.int64)
    rows = (xs, ys, zs, hit, cand)
    count = _capsule_lists_into(a, b, cap_r, obs_c, obs_r, slack, start, idx, rows)
    return start, idx[:count]


@kernel
def _capsule_lists_into(a, b, cap_r, obs_c, obs_r, slack, start, idx, rows) -> int:
    """:func:`capsule_lists` into ``start`` ``(m + 1,)`` (zeros) and ``idx``; the count.

    ``rows``: the spheres' coordinates as rows ``xs, ys, zs`` ``(n,)`` and scratch ``hit``
    ``(n,)`` bool, ``cand`` ``(n,)`` int64. Per capsule, its bounding sphere's test of every
    sphere in a loop without branches (in vector registers), the spheres that pass it gathered
    without branches, then the exact test of those, in order."""
    xs, ys, zs, hit, cand = rows
    n = obs_c.shape[0]
    count = 0
    for i in range(cap_r.shape[0]):
        m0, m1, m2 = 0.5 * (a[i, 0] + b[i, 0]), 0.5 * (a[i, 1] + b[i, 1]), 0.5 * (a[i, 2] + b[i, 2])
        acc = 0.0
        for r in range(3):
            d = b[i, r] - a[i, r]
            acc += d**2
        half = 0.5 * np.sqrt(acc)
        base = half + cap_r[i]
        sl = slack[i]
        for k in range(n):
            lim = base + obs_r[k] + sl
            e0, e1, e2 = xs[k] - m0, ys[k] - m1, zs[k] - m2
            hit[k] = e0 * e0 + e1 * e1 + e2 * e2 <= lim * lim
        c = 0
        for k in range(n):
            cand[c] = k
            c += hit[k]
        for s in range(c):
            k = cand[s]
            if point_segment(obs_c[k], a[i], b[i]) - cap_r[i] - obs_r[k] <= sl:
                idx[count] = k
                count += 1
        start[i + 1] = count
    return count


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
    c = np.empty(3)
    for k in range(obs_c.shape[0]):
        for r in range(3):
            c[r] = obs_c[k, r] + t * obs_v[k, r]
        vk = np.sqrt(obs_v[k, 0] ** 2 + obs_v[k, 1] ** 2 + obs_v[k, 2] ** 2)
        slack = distance + obs_r[k] + vk * duration
        for i in range(m):
            lim = halves[i] + cap_r[i] + slack
            e0, e1, e2 = c[0] - mids[i, 0], c[1] - mids[i, 1], c[2] - mids[i, 2]
            if e0 * e0 + e1 * e1 + e2 * e2 > lim * lim:
                continue
            if point_segment(c, a[i], b[i]) - cap_r[i] <= slack:
                keep[count] = k
                count += 1
                break
    return keep[:count]


#: The cost model by which :func:`near_spheres_grid` chooses between visiting the capsules'
#: cells and sweeping (see :func:`query_boxes`), in ns: visiting costs ``CELLS_ROW`` a row of
#: cells read (a run of ``items``) and ``CELLS_VISIT`` a sphere found there (tested alone); the
#: sweep ``SWEEP_SLAB`` a sphere of a capsule's slab (tested in vector registers,
#: :func:`vofabrik.geometry.sweep.mark_near`) and ``SWEEP_SPHERE`` a static sphere (its rows
#: gathered). Fitted to queries timed both ways (see ``docs/benchmarks.md``): the cells win
#: almost everywhere since each row is read as one run, the sweep where a long arm's many boxes
#: are mostly empty rows.
CELLS_ROW = 2.1
CELLS_VISIT = 2.0
SWEEP_SLAB = 3.3
SWEEP_SPHERE = 1.7


@njit(cache=True)
def near_spheres_grid(
    origins,
    axes,
    cap_frame,
    cap_a,
    cap_b,
    cap_r,
    q,
    obs_c,
    obs_r,
    obs_v,
    t,
    duration,
    distance,
    geo,
    start,
    items,
    cell,
    r_max,
    moving,
):
    """:func:`near_spheres` with the static spheres found through a grid (same result).

    ``geo``, ``start``, ``items``, ``cell``: a :func:`vofabrik.geometry.grid.build` grid over the
    static spheres (``items`` holding their indices into ``obs_c``), ``r_max`` their largest
    radius; ``moving``: indices of the moving spheres, tested one by one. Each capsule visits the
    cells of its box grown by the reach (:func:`near_cells`), unless the cost model
    (:data:`CELLS_ROW` ...) rates one sweep over the static spheres cheaper
    (:func:`near_sweep`). Either way a static sphere is kept when some capsule passes the two
    tests of :func:`vofabrik.geometry.sweep.near_test`, so both give the same spheres.
    """
    a, b, mids, reach, boxes, dims, sweep = query_boxes(
        origins, axes, cap_frame, cap_a, cap_b, cap_r, q, distance, geo, start, cell, r_max
    )
    n = obs_c.shape[0]
    keep = np.empty(n, dtype=np.int64)
    seen = np.zeros(n, dtype=np.bool_)  # the spheres kept
    if sweep:
        count = near_sweep(
            a, b, cap_r, mids, reach, boxes, dims, obs_c, obs_r, distance, start, items, keep
        )
        for s in range(count):
            seen[keep[s]] = True
    else:
        count = _near_cells(
            a, b, cap_r, mids, reach, boxes, dims, obs_c, obs_r, distance, start, items, keep,
            seen,
        )  # fmt: skip
    m = cap_r.shape[0]
    c = np.empty(3)
    for kk in range(moving.shape[0]):
        k = moving[kk]
        for r in range(3):
            c[r] = obs_c[k, r] + t * obs_v[k, r]
        vk = np.sqrt(obs_v[k, 0] ** 2 + obs_v[k, 1] ** 2 + obs_v[k, 2] ** 2)
        slack = distance + obs_r[k] + vk * duration
        for i in range(m):
            if point_segment(c, a[i], b[i]) - cap_r[i] <= slack:
                keep[count] = k
                seen[k] = True
                count += 1
                break
    if n > SORT_RATIO * count:
        return np.sort(keep[:count])
    return keep[: in_order(seen, keep)]


#: :func:`near_spheres_grid` sorts the spheres it keeps when they are fewer than one in this many
#: of all, and otherwise reads them in order from its marks (:func:`in_order`, a pass over every
#: sphere's mark, which costs less than sorting unless few are kept).
SORT_RATIO = 24


@kernel
def in_order(marks: np.ndarray, out: np.ndarray) -> int:
    """The indices of ``marks`` ``(n,)`` bool that are set, ascending, into ``out`` ``(n,)``
    int64 (overwritten); their count. Without branches."""
    count = 0
    for k in range(marks.shape[0]):
        out[count] = k
        count += marks[k]
    return count


@njit(cache=True)
def query_boxes(
    origins, axes, cap_frame, cap_a, cap_b, cap_r, q, distance, geo, start, cell, r_max
):
    """What :func:`near_spheres_grid`'s two ways share: the capsules' axis end points ``a, b``
    and bounding spheres (``mids`` ``(m, 3)``, ``reach`` ``(m,)``: a sphere farther from a
    centre than the reach plus its radius fails the exact test; slack 1e-9 m for rounding), the
    cells of their boxes grown by the reach (``boxes`` ``(m, 6)``: low and high cell per axis,
    of the grid's ``dims``) and *sweep*: whether the cost model (:data:`CELLS_ROW` ...) rates a
    sweep cheaper than the visits, from the rows of cells in the boxes, the spheres in them
    (counted once per capsule, from the grid's offsets ``start``, a row of cells along z at a
    time) and the spheres of the boxes' slabs of x cells."""
    F = frames(origins, axes, q)
    a = transform_points(F, cap_frame, cap_a)
    b = transform_points(F, cap_frame, cap_b)
    m = cap_r.shape[0]
    dims = np.array([int(geo[3]), int(geo[4]), int(geo[5])])
    per_x = dims[1] * dims[2]
    boxes = np.empty((m, 6), dtype=np.int64)
    mids, reach = bounding(a, b, cap_r, distance)
    rows = 0  # the rows of cells the capsules' boxes hold
    visits = 0  # the spheres in the capsules' cells, counted once per capsule
    slab = 0  # the spheres in the capsules' slabs of x cells (what the sweep tests)
    for i in range(m):
        grow = cap_r[i] + distance + r_max + 1e-9
        for r in range(3):
            lo = min(a[i, r], b[i, r]) - grow
            hi = max(a[i, r], b[i, r]) + grow
            top = float(dims[r] - 1)  # clamp in floating point: no integer overflow
            boxes[i, r] = int(min(top, max(0.0, np.floor((lo - geo[r]) / cell))))
            boxes[i, 3 + r] = int(min(top, max(-1.0, np.floor((hi - geo[r]) / cell))))
        if boxes[i, 5] < boxes[i, 2] or boxes[i, 4] < boxes[i, 1] or boxes[i, 3] < boxes[i, 0]:
            continue
        rows += (boxes[i, 3] - boxes[i, 0] + 1) * (boxes[i, 4] - boxes[i, 1] + 1)
        slab += start[(boxes[i, 3] + 1) * per_x] - start[boxes[i, 0] * per_x]
        for cx in range(boxes[i, 0], boxes[i, 3] + 1):
            for cy in range(boxes[i, 1], boxes[i, 4] + 1):
                row = (cx * dims[1] + cy) * dims[2]
                visits += start[row + boxes[i, 5] + 1] - start[row + boxes[i, 2]]
    cells_cost = CELLS_ROW * rows + CELLS_VISIT * visits
    sweep_cost = SWEEP_SLAB * slab + SWEEP_SPHERE * start[start.shape[0] - 1]
    return a, b, mids, reach, boxes, dims, sweep_cost < cells_cost


@njit(cache=True)
def near_cells(a, b, cap_r, mids, reach, boxes, dims, obs_c, obs_r, distance, start, items, keep):
    """The static spheres (``items``) near the capsules, each capsule visiting the cells of its
    box (see :func:`query_boxes`); their count, written to ``keep``."""
    seen = np.zeros(obs_c.shape[0], dtype=np.bool_)
    return _near_cells(a, b, cap_r, mids, reach, boxes, dims, obs_c, obs_r, distance, start, items,
                       keep, seen)  # fmt: skip


@kernel
def _near_cells(
    a, b, cap_r, mids, reach, boxes, dims, obs_c, obs_r, distance, start, items, keep, seen
):
    """:func:`near_cells` with its marks ``seen`` ``(spheres,)`` bool, all False on entry.

    A row of cells along z is one run of ``items`` (the cells are numbered z fastest), so each
    row is read as one range, not cell by cell: the same spheres in the same order, without the
    per-cell bookkeeping (a capsule's box holds hundreds of cells)."""
    count = 0
    for i in range(cap_r.shape[0]):
        for cx in range(boxes[i, 0], boxes[i, 3] + 1):
            for cy in range(boxes[i, 1], boxes[i, 4] + 1):
                row = (cx * dims[1] + cy) * dims[2]
                for s in range(start[row + boxes[i, 2]], start[row + boxes[i, 5] + 1]):
                    k = items[s]
                    if seen[k]:
                        continue
                    if near_test(a, b, cap_r, mids, reach, obs_c, obs_r, distance, i, k):
                        seen[k] = True
                        keep[count] = k
                        count += 1
    return count


@njit(cache=True)
def near_sweep(a, b, cap_r, mids, reach, boxes, dims, obs_c, obs_r, distance, start, items, keep):
    """The static spheres (``items``) near the capsules, by one sweep; their count, written to
    ``keep``. :func:`vofabrik.geometry.sweep.mark_near` marks the candidates, each capsule
    asked about the spheres of the grid's slab of x cells its box spans (they come one after
    another in ``items``; see :func:`query_boxes`); only they take the exact tests, capsule by
    capsule from the one that kept the sphere before."""
    n = items.shape[0]
    m = cap_r.shape[0]
    xs, ys, zs, rs = rows(obs_c, obs_r, items)
    lo_s = np.zeros(m, dtype=np.int64)
    hi_s = np.zeros(m, dtype=np.int64)
    per_x = dims[1] * dims[2]  # cells in a slab of one x cell
    for i in range(m):
        if boxes[i, 3] >= boxes[i, 0] and boxes[i, 4] >= boxes[i, 1] and boxes[i, 5] >= boxes[i, 2]:
            lo_s[i] = start[boxes[i, 0] * per_x]
            hi_s[i] = start[(boxes[i, 3] + 1) * per_x]
    hit = np.zeros(n, dtype=np.bool_)
    mark_near(xs, ys, zs, rs, a, b, cap_r, distance, hit, lo_s, hi_s)
    return keep_marked(a, b, cap_r, mids, reach, obs_c, obs_r, distance, items, hit, keep)


@njit(cache=True)
def gather_spheres(
    idx: np.ndarray, centers: np.ndarray, radii: np.ndarray, velocities: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``centers[idx]``, ``radii[idx]``, ``velocities[idx]`` as new contiguous arrays."""
    k = idx.shape[0]
    c = np.empty((k, 3))
    r = np.empty(k)
    v = np.empty((k, 3))
    for s in range(k):
        i = idx[s]
        r[s] = radii[i]
        for d in range(3):
            c[s, d] = centers[i, d]
            v[s, d] = velocities[i, d]
    return c, r, v


@kernel
def motion_bound(q0: np.ndarray, q1: np.ndarray, reach: np.ndarray) -> float:
    """Bound on how far any point of the arm moves along ``q0 → q1`` [m]."""
    disp = 0.0
    for j in range(q0.shape[0]):
        disp += abs(q1[j] - q0[j]) * reach[j]
    return disp

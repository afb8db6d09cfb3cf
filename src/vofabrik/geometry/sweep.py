"""Which spheres lie near a set of capsules, by a sweep that runs in vector registers.

The exact test of a sphere ``(c, r)`` against a capsule (axis ``a``-``b``, radius ``ρ``) is
``|c - segment| - ρ <= distance + r`` (:func:`vofabrik.geometry.distance.point_segment`). Asking
it of every sphere and capsule costs a division and a square root each and a branch on the
answer. :func:`mark_near` instead computes, capsule by capsule over all spheres in a loop without
branches, the squared distance to the segment with the division replaced by a product with the
reciprocal and compares it with ``(ρ + distance + r + 1e-9)²``: a test that every sphere passing
the exact one passes too (the two differ by rounding, some 1e-16 m, far inside the 1e-9 m
allowance), so the exact test is needed only for the few it marks. Compiled.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel
from vofabrik.geometry.distance import point_segment

#: Allowance of the sweep's test over the exact one [m].
SLACK = 1e-9


@kernel
def mark_near(
    xs: np.ndarray,
    ys: np.ndarray,
    zs: np.ndarray,
    rs: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    cap_r: np.ndarray,
    distance: float,
    hit: np.ndarray,
    first: np.ndarray,
    last: np.ndarray,
) -> None:
    """Set ``hit[s]`` (``(n,)`` bool) for each sphere ``s`` that may lie within ``distance`` [m]
    of some capsule; never leaves unset one that does, among the spheres ``first[i] <= s <
    last[i]`` that capsule ``i`` is asked about (``(m,)`` int64 each; the caller knows the others
    to be out of its reach).

    Spheres as coordinate rows ``xs, ys, zs`` and radii ``rs``, each ``(n,)`` [m]; capsules as
    axis end points ``a, b`` ``(m, 3)`` [m] and radii ``cap_r`` ``(m,)`` [m]. ``hit`` is not
    cleared first.
    """
    for i in range(cap_r.shape[0]):
        a0, a1, a2 = a[i, 0], a[i, 1], a[i, 2]
        u0, u1, u2 = b[i, 0] - a0, b[i, 1] - a1, b[i, 2] - a2
        den = u0 * u0 + u1 * u1 + u2 * u2
        inv = 1.0 / den if den > 0.0 else 0.0
        lim = cap_r[i] + distance + SLACK
        for s in range(first[i], last[i]):
            e0, e1, e2 = xs[s] - a0, ys[s] - a1, zs[s] - a2
            t = (e0 * u0 + e1 * u1 + e2 * u2) * inv
            t = min(1.0, max(0.0, t))
            d0, d1, d2 = e0 - t * u0, e1 - t * u1, e2 - t * u2
            reach = lim + rs[s]
            hit[s] |= (d0 * d0 + d1 * d1 + d2 * d2) <= reach * reach


@njit(cache=True, inline="always")
def near_test(a, b, cap_r, mids, reach, obs_c, obs_r, distance, i, k) -> bool:
    """The exact test: whether sphere ``k`` (of ``obs_c`` ``(n, 3)``, ``obs_r`` ``(n,)`` [m]) is
    within ``distance`` [m] of capsule ``i`` (axis ``a[i]``-``b[i]``, radius ``cap_r[i]``): the
    capsule's bounding sphere first (centre ``mids[i]``, ``reach[i]`` = half its length plus
    its radius, ``distance`` and 1e-9 m), then the distance to the axis."""
    c0 = obs_c[k, 0] - mids[i, 0]
    c1 = obs_c[k, 1] - mids[i, 1]
    c2 = obs_c[k, 2] - mids[i, 2]
    lim = reach[i] + obs_r[k]
    if c0 * c0 + c1 * c1 + c2 * c2 > lim * lim:
        return False
    return point_segment(obs_c[k], a[i], b[i]) - cap_r[i] <= distance + obs_r[k]


@kernel
def keep_marked(a, b, cap_r, mids, reach, obs_c, obs_r, distance, idx, hit, keep) -> int:
    """The spheres ``idx[s]`` with ``hit[s]`` that pass :func:`near_test` with some capsule,
    in the order of ``idx``, written to ``keep``; their count. Each tries first the capsule that
    kept the sphere before it (neighbours are usually near the same capsule), then the others
    in turn; the answer does not depend on that order."""
    m = cap_r.shape[0]
    count = 0
    first = 0
    for s in range(idx.shape[0]):
        if not hit[s]:
            continue
        k = idx[s]
        for step in range(m):
            i = first + step
            if i >= m:
                i -= m
            if near_test(a, b, cap_r, mids, reach, obs_c, obs_r, distance, i, k):
                keep[count] = k
                count += 1
                first = i
                break
    return count


@njit(cache=True, inline="always")
def rows(obs_c, obs_r, idx):
    """The spheres ``idx`` ``(n,)`` of ``obs_c`` ``(N, 3)``, ``obs_r`` ``(N,)`` as the coordinate
    rows and radii :func:`mark_near` takes: ``(xs, ys, zs, rs)``, each ``(n,)`` [m]."""
    n = idx.shape[0]
    xs, ys, zs, rs = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for s in range(n):
        k = idx[s]
        xs[s], ys[s], zs[s], rs[s] = obs_c[k, 0], obs_c[k, 1], obs_c[k, 2], obs_r[k]
    return xs, ys, zs, rs


@njit(cache=True, inline="always")
def bounding(a, b, cap_r, distance):
    """The capsules' bounding spheres for :func:`near_test`: centres ``(m, 3)`` and reaches
    ``(m,)`` (half the length plus the radius, ``distance`` and 1e-9 m for rounding) [m]."""
    m = cap_r.shape[0]
    mids = np.empty((m, 3))
    reach = np.empty(m)
    for i in range(m):
        for r in range(3):
            mids[i, r] = 0.5 * (a[i, r] + b[i, r])
        e0, e1, e2 = b[i, 0] - a[i, 0], b[i, 1] - a[i, 1], b[i, 2] - a[i, 2]
        reach[i] = 0.5 * np.sqrt(e0 * e0 + e1 * e1 + e2 * e2) + cap_r[i] + distance + 1e-9
    return mids, reach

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

#: Allowance of the sweep's test over the exact one [m].
SLACK = 1e-9


@njit(cache=True)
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

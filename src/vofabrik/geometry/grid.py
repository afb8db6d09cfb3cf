"""A uniform grid over sphere centres, for "which spheres are near this segment" queries.

Built once per scene over its static spheres, and again on each new sensor frame over those and
the frame's spheres (:func:`build_pair`, without concatenating them first); a query visits the
cells that overlap the segment's bounding box grown by a distance and tests the spheres found
there exactly. Compiled.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik._jit.kernel import kernel

#: Most cells a grid may have; a larger box gets coarser cells.
MAX_CELLS = 1 << 21


@njit(cache=True)
def build(centers: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Grid over ``centers`` ``(m, 3)`` with cubic cells of side ``cell`` [m] (or coarser).

    Returns:
        ``(geo, start, items, cell)``: ``geo = [ox, oy, oz, nx, ny, nz]`` (the grid's corner [m]
        and its cells per axis), the CSR offsets per cell ``(cells + 1,)``, the sphere indices
        cell by cell ``(m,)`` (ascending within a cell) and the cell side used [m].
    """
    m = centers.shape[0]
    return build_pair(centers, np.arange(m), np.zeros((0, 3)), 0, cell)


@njit(cache=True)
def build_pair(
    first: np.ndarray, first_index: np.ndarray, second: np.ndarray, offset: int, cell: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """:func:`build` over ``first`` ``(m, 3)`` followed by ``second`` ``(k, 3)`` [m], with the
    items named ``first_index[i]`` ``(m,)`` for ``first[i]`` and ``offset + j`` for ``second[j]``.

    With ``first_index`` ascending and below ``offset``, the result is exactly ``build`` over the
    concatenation with its items mapped through ``concatenate([first_index, offset + arange(k)])``
    (the same corner, cells, offsets, and items ascending within a cell), without forming the
    concatenation: the planner's update for a new sensor frame.
    """
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    bounds(first, lo, hi)
    bounds(second, lo, hi)
    return build_within(first, first_index, second, offset, cell, lo, hi)


@njit(cache=True)
def build_within(
    first: np.ndarray,
    first_index: np.ndarray,
    second: np.ndarray,
    offset: int,
    cell: float,
    lo: np.ndarray,
    hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """:func:`build_pair` given the bounds of both sets, ``lo`` and ``hi`` ``(3,)`` [m] (their
    smallest and largest coordinates per axis; ``inf`` and ``-inf`` when both are empty), for
    a caller that knows them without a pass over the centres. ``lo`` and ``hi`` may be changed."""
    m = first.shape[0]
    n = m + second.shape[0]
    if n == 0:
        lo[:] = 0.0
        hi[:] = 0.0
    dims = np.ones(3, dtype=np.int64)
    while True:  # cells per axis counted in floating point first: no integer overflow
        total_f = 1.0
        for r in range(3):
            total_f *= np.floor((hi[r] - lo[r]) / cell) + 1.0
        if total_f <= MAX_CELLS:
            break
        cell *= 2.0
    total = 1
    for r in range(3):
        dims[r] = int(np.floor((hi[r] - lo[r]) / cell)) + 1
        total *= dims[r]
    count = np.zeros(total + 1, dtype=np.int64)
    key = np.empty(n, dtype=np.int64)
    _keys(first, lo, dims, cell, key, 0, count)
    _keys(second, lo, dims, cell, key, m, count)
    for k in range(total):
        count[k + 1] += count[k]
    fill = count[:-1].copy()
    items = np.empty(n, dtype=np.int64)
    for i in range(n):  # ascending i within each cell
        items[fill[key[i]]] = first_index[i] if i < m else offset + i - m
        fill[key[i]] += 1
    geo = np.array([lo[0], lo[1], lo[2], float(dims[0]), float(dims[1]), float(dims[2])])
    return geo, count, items, cell


@kernel
def bounds(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """Lower ``lo`` and raise ``hi`` ``(3,)`` to the bounds of ``points`` ``(k, 3)`` [m]."""
    x0, y0, z0 = lo[0], lo[1], lo[2]
    x1, y1, z1 = hi[0], hi[1], hi[2]
    for i in range(points.shape[0]):  # in scalars: no stores in the loop
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        x0, x1 = min(x0, x), max(x1, x)
        y0, y1 = min(y0, y), max(y1, y)
        z0, z1 = min(z0, z), max(z1, z)
    lo[0], lo[1], lo[2] = x0, y0, z0
    hi[0], hi[1], hi[2] = x1, y1, z1


@kernel
def _keys(points, lo, dims, cell, key, at, count) -> None:
    """The cell of each of ``points`` ``(k, 3)`` into ``key[at:at + k]``, counted in
    ``count[cell + 1]``: per axis ``(p - lo) * (1 / cell)`` truncated, clamped to the grid.

    By multiplying, not dividing (divisions are slow, and three a sphere would dominate a sensor
    frame's grid): the product differs from the quotient by under ``3e-16`` of itself, so a
    sphere can land in the neighbouring cell only within that of a cell face, far inside the
    ``1e-9`` m by which the queries grow their boxes
    (:func:`vofabrik.safety.configuration.query_boxes`). Clamped in floating point, then
    truncated: the same cells as truncating first (a product in ``(-1, 0)`` truncates to 0 either
    way), one conversion fewer to wait for."""
    inv = 1.0 / cell
    l0, l1, l2 = lo[0], lo[1], lo[2]
    d1, d2 = dims[1], dims[2]
    t0, t1, t2 = float(dims[0] - 1), float(d1 - 1), float(d2 - 1)
    for i in range(points.shape[0]):
        c0 = int(min(t0, max(0.0, (points[i, 0] - l0) * inv)))
        c1 = int(min(t1, max(0.0, (points[i, 1] - l1) * inv)))
        c2 = int(min(t2, max(0.0, (points[i, 2] - l2) * inv)))
        k = (c0 * d1 + c1) * d2 + c2
        key[at + i] = k
        count[k + 1] += 1

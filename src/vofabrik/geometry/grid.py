"""A uniform grid over sphere centres, for "which spheres are near this segment" queries.

Built once per scene (static spheres only); a query visits the cells that overlap the segment's
bounding box grown by a distance and tests the spheres found there exactly. Compiled.
"""

from __future__ import annotations

import numpy as np
from numba import njit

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
    lo = np.zeros(3)
    hi = np.zeros(3)
    if m:
        for r in range(3):
            lo[r] = centers[:, r].min()
            hi[r] = centers[:, r].max()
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
    key = np.empty(m, dtype=np.int64)
    for i in range(m):
        k = 0
        for r in range(3):
            c = min(dims[r] - 1, max(0, int((centers[i, r] - lo[r]) / cell)))
            k = k * dims[r] + c
        key[i] = k
        count[k + 1] += 1
    for k in range(total):
        count[k + 1] += count[k]
    fill = count[:-1].copy()
    items = np.empty(m, dtype=np.int64)
    for i in range(m):  # ascending i within each cell
        items[fill[key[i]]] = i
        fill[key[i]] += 1
    geo = np.array([lo[0], lo[1], lo[2], float(dims[0]), float(dims[1]), float(dims[2])])
    return geo, count, items, cell

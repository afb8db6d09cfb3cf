"""Occupied voxels of a point set, compiled: the fast core of the voxel sphere cover.

A point ``p`` lies in the voxel of integer index ``floor(p / voxel)``. The occupied voxels come out
in lexicographic order of their indices (x, then y, then z), each once: the same set and order as
``np.unique(np.floor(p / voxel), axis=0)``, in O(points + voxels of the bounding box) when that box
is small (a dense mark array) and O(points log points) otherwise (a sort).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik.geometry.grid import bounds

#: The dense mark array is used while the points' bounding box has at most this many voxels per
#: point (plus a constant); beyond, the keys are sorted instead.
DENSE_PER_POINT = 16
DENSE_MIN = 1 << 16
#: Largest number of voxels in the bounding box for the linear-key path (int64 headroom).
LINEAR_MAX = 2.0**62


#: Relative bound on ``|fl(x * fl(1 / v)) - x / v|`` (two roundings, ``2u + u²`` with
#: ``u = 2**-53``), with a factor of two to spare: within it of an integer, the product's floor
#: may differ from the quotient's (see :func:`marks`).
_MUL_TOL = 5e-16


@njit(cache=True)
def _key(p: np.ndarray, i: int, voxel: float, lo: np.ndarray, dims: np.ndarray) -> np.int64:
    """Linear key of point ``p[i]``'s voxel in the box of voxels from ``lo``, ``dims`` per axis."""
    k0 = np.int64(np.floor(p[i, 0] / voxel)) - lo[0]
    k1 = np.int64(np.floor(p[i, 1] / voxel)) - lo[1]
    k2 = np.int64(np.floor(p[i, 2] / voxel)) - lo[2]
    return (k0 * dims[1] + k1) * dims[2] + k2


@njit(cache=True)
def box(points: np.ndarray, voxel: float) -> tuple[bool, np.ndarray, np.ndarray]:
    """The box of voxels that holds ``points`` ``(k, 3)`` [m] (``k >= 1``): ``(ok, lo, dims)``,
    ``lo`` its lowest voxel index, ``dims`` its voxels per axis; ``ok`` False when it has more
    than :data:`LINEAR_MAX` voxels (no 64-bit linear keys).

    From the extreme coordinates (``floor(p / voxel)`` is monotone in ``p``): a pass without
    divisions (:func:`vofabrik.geometry.grid.bounds`), which also brings a fresh frame's points
    into the cache."""
    lo_p = np.full(3, np.inf)
    hi_p = np.full(3, -np.inf)
    bounds(points, lo_p, hi_p)
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for r in range(3):
        lo[r] = np.int64(np.floor(lo_p[r] / voxel))
        hi[r] = np.int64(np.floor(hi_p[r] / voxel))
    span = 1.0
    for r in range(3):
        span *= float(hi[r] - lo[r]) + 1.0
    return span < LINEAR_MAX, lo, hi - lo + 1


@njit(cache=True)
def markable(points: np.ndarray, dims: np.ndarray) -> bool:
    """Whether a box of ``dims`` voxels is small enough for a mark array over it, for ``points``."""
    return dims[0] * dims[1] * dims[2] <= DENSE_PER_POINT * points.shape[0] + DENSE_MIN


@njit(cache=True)
def marks(
    points: np.ndarray, voxel: float, lo: np.ndarray, dims: np.ndarray
) -> tuple[np.ndarray, int]:
    """A mark (1) for each occupied voxel of the box ``lo``, ``dims`` ``(cells,)`` uint8 (linear
    keys, z fastest) and the number of them.

    Each index is taken as ``floor(p * (1 / voxel))`` unless that product lies so near an integer
    that its floor may differ from ``floor(p / voxel)``'s (:data:`_MUL_TOL`, with the box's
    largest index for ``|f|``); then by the division: exactly the division's voxels (a division
    costs several multiplications, and three a point would be most of the cover's time). The marks
    are set without branches (a point's voxel seen before or not is a coin toss)."""
    inv = 1.0 / voxel
    mark = np.zeros(dims[0] * dims[1] * dims[2], dtype=np.uint8)
    big = 1.0
    for r in range(3):
        big = max(big, abs(float(lo[r])), abs(float(lo[r] + dims[r])))
    tol = (big + 2.0) * _MUL_TOL
    top = 1.0 - tol
    l0, l1, l2 = lo[0], lo[1], lo[2]
    d1, d2 = dims[1], dims[2]
    count = 0
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        f0, f1, f2 = x * inv, y * inv, z * inv
        k0, k1, k2 = np.floor(f0), np.floor(f1), np.floor(f2)
        e0, e1, e2 = f0 - k0, f1 - k1, f2 - k2
        if not ((min(e0, min(e1, e2)) > tol) & (max(e0, max(e1, e2)) < top)):  # rare (or NaN)
            k0, k1, k2 = np.floor(x / voxel), np.floor(y / voxel), np.floor(z / voxel)
        key = ((np.int64(k0) - l0) * d1 + np.int64(k1) - l1) * d2 + np.int64(k2) - l2
        count += 1 - mark[key]
        mark[key] = 1
    return mark, count


@njit(cache=True)
def _sorted_keys(points: np.ndarray, voxel: float, lo: np.ndarray, dims: np.ndarray) -> np.ndarray:
    """The occupied voxels' linear keys in the box ``lo``, ``dims``, ascending, each once (by a
    sort: for boxes too large to mark)."""
    n = points.shape[0]
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        keys[i] = _key(points, i, voxel, lo, dims)
    srt = np.sort(keys)
    count = 1
    for i in range(1, n):
        if srt[i] != srt[i - 1]:
            count += 1
    uniq = np.empty(count, dtype=np.int64)
    uniq[0] = srt[0]
    j = 1
    for i in range(1, n):
        if srt[i] != srt[i - 1]:
            uniq[j] = srt[i]
            j += 1
    return uniq


@njit(cache=True)
def scan(
    mark: np.ndarray, lo: np.ndarray, dims: np.ndarray, out: np.ndarray, scale: float, shift: float
) -> None:
    """Write ``(index + shift) * scale`` of each voxel marked in ``mark`` into ``out``, in order
    of linear keys. Every voxel's row is written and kept only if marked (no branches), so
    ``out`` has one row more than the marks. The z values of a row are computed once (the same
    expression)."""
    zs = np.empty(dims[2])
    for c in range(dims[2]):
        zs[c] = (float(c + lo[2]) + shift) * scale
    j = 0
    key = 0
    for a in range(dims[0]):
        x = (float(a + lo[0]) + shift) * scale
        for b in range(dims[1]):
            y = (float(b + lo[1]) + shift) * scale
            for c in range(dims[2]):
                out[j, 0] = x
                out[j, 1] = y
                out[j, 2] = zs[c]
                j += mark[key]
                key += 1


@njit(cache=True)
def _decode(
    uniq: np.ndarray, lo: np.ndarray, dims: np.ndarray, out: np.ndarray, scale: float, shift: float
) -> None:
    """:func:`scan` for keys ``uniq`` (ascending) instead of marks."""
    for j in range(uniq.shape[0]):
        k = uniq[j]
        out[j, 2] = (float(k % dims[2] + lo[2]) + shift) * scale
        k //= dims[2]
        out[j, 1] = (float(k % dims[1] + lo[1]) + shift) * scale
        out[j, 0] = (float(k // dims[1] + lo[0]) + shift) * scale


@njit(cache=True)
def _voxels(
    points: np.ndarray, voxel: float, scale: float, shift: float
) -> tuple[bool, np.ndarray]:
    """``(index + shift) * scale`` ``(v, 3)`` for each voxel that holds any of ``points``, in
    lexicographic order of the indices; ``ok`` False (no rows) for an astronomical box."""
    if points.shape[0] == 0:
        return True, np.zeros((0, 3))
    ok, lo, dims = box(points, voxel)
    if not ok:
        return False, np.zeros((0, 3))
    if markable(points, dims):
        mark, count = marks(points, voxel, lo, dims)
        out = np.empty((count + 1, 3))
        scan(mark, lo, dims, out, scale, shift)
        return True, out[:count]
    uniq = _sorted_keys(points, voxel, lo, dims)
    out = np.empty((uniq.shape[0], 3))
    _decode(uniq, lo, dims, out, scale, shift)
    return True, out


@njit(cache=True)
def occupied(points: np.ndarray, voxel: float) -> tuple[bool, np.ndarray]:
    """Integer indices ``(v, 3)`` of the voxels that hold any of ``points`` ``(k, 3)`` [m].

    Returns ``(ok, voxels)``; ``ok`` is False (and ``voxels`` empty) when the points' bounding
    box spans more than :data:`LINEAR_MAX` voxels (no 64-bit linear keys). The caller keeps
    ``|p| / voxel`` below ``2**52`` (see ``obstacles._voxel_range``).
    """
    ok, idx = _voxels(points, voxel, 1.0, 0.0)
    out = np.empty((idx.shape[0], 3), dtype=np.int64)
    for j in range(idx.shape[0]):
        for r in range(3):
            out[j, r] = np.int64(idx[j, r])
    return ok, out


@njit(cache=True)
def centres(points: np.ndarray, voxel: float) -> tuple[bool, np.ndarray]:
    """Centres ``(v, 3)`` [m] of the voxels that hold any of ``points`` ``(k, 3)`` [m], in the
    order of :func:`occupied`: ``(index + 0.5) * voxel``, the same values as computing that from
    :func:`occupied`'s indices in numpy, without the intermediate arrays. ``ok`` as there."""
    return _voxels(points, voxel, voxel, 0.5)


def occupied_voxels(points: np.ndarray, voxel: float) -> np.ndarray:
    """:func:`occupied`, falling back to ``np.unique`` when the bounding box is astronomically
    large (points spread over more than ``2**62`` voxels)."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    ok, out = occupied(pts, float(voxel))
    if ok:
        return out
    return np.unique(np.floor(pts / voxel).astype(np.int64), axis=0)


def voxel_centres(points: np.ndarray, voxel: float) -> np.ndarray:
    """Centres ``(v, 3)`` [m] of the voxels that hold any of ``points`` ``(k, 3)`` [m]: the
    values and order of ``(occupied_voxels(points, voxel) + 0.5) * voxel`` (compiled in one pass
    over the voxels, the usual case; through :func:`occupied_voxels` for astronomical boxes)."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    ok, out = centres(pts, float(voxel))
    if ok:
        return out
    return (occupied_voxels(pts, voxel) + 0.5) * voxel

"""Closest-point distances between segments and points (compiled), the solver's own checks."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def point_segment(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from point ``x`` to segment ``a``-``b`` (all ``(3,)``) [m]."""
    ab0, ab1, ab2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    ax0, ax1, ax2 = x[0] - a[0], x[1] - a[1], x[2] - a[2]
    den = ab0 * ab0 + ab1 * ab1 + ab2 * ab2
    t = 0.0
    if den > 0.0:
        t = (ax0 * ab0 + ax1 * ab1 + ax2 * ab2) / den
        t = min(1.0, max(0.0, t))
    d0, d1, d2 = ax0 - t * ab0, ax1 - t * ab1, ax2 - t * ab2
    return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@njit(cache=True, inline="always")
def segment_params(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray):
    """Parameters ``(s, t)`` in [0, 1] of the closest points ``p1 + s (q1 − p1)`` and
    ``p2 + t (q2 − p2)`` of two segments (all ``(3,)``).

    The clamped parametric method (Ericson, *Real-Time Collision Detection*, 5.1.9), with
    degenerate (point) segments handled; scalar arithmetic, no temporaries.
    """
    u0, u1, u2 = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    v0, v1, v2 = q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]
    r0, r1, r2 = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    a = u0 * u0 + u1 * u1 + u2 * u2
    e = v0 * v0 + v1 * v1 + v2 * v2
    f = v0 * r0 + v1 * r1 + v2 * r2
    eps = 1e-18
    if a <= eps and e <= eps:
        return 0.0, 0.0
    if a <= eps:
        return 0.0, min(1.0, max(0.0, f / e))
    c = u0 * r0 + u1 * r1 + u2 * r2
    if e <= eps:
        return min(1.0, max(0.0, -c / a)), 0.0
    b = u0 * v0 + u1 * v1 + u2 * v2
    den = a * e - b * b
    s = min(1.0, max(0.0, (b * f - c * e) / den)) if den > eps * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t = 0.0
        s = min(1.0, max(0.0, -c / a))
    elif t > 1.0:
        t = 1.0
        s = min(1.0, max(0.0, (b - c) / a))
    return s, t


@njit(cache=True, inline="always")
def segment_segment(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Distance between segments ``p1``-``q1`` and ``p2``-``q2`` (all ``(3,)``) [m], at the
    closest points of :func:`segment_params`."""
    s, t = segment_params(p1, q1, p2, q2)
    u0, u1, u2 = q1[0] - p1[0], q1[1] - p1[1], q1[2] - p1[2]
    v0, v1, v2 = q2[0] - p2[0], q2[1] - p2[1], q2[2] - p2[2]
    r0, r1, r2 = p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]
    x0 = r0 + u0 * s - v0 * t
    x1 = r1 + u1 * s - v1 * t
    x2 = r2 + u2 * s - v2 * t
    return np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)

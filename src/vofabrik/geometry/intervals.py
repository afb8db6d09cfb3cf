"""The forbidden interval of one revolute joint against one sphere, in closed form.

Rotating joint ``j`` (pivot ``p``, unit axis ``a``, base frame) by ``θ`` turns every point ``x`` of
its link about the axis: ``x(θ) - p = R(a, θ)(x - p)``. For an obstacle sphere ``(c, r)`` and
``d = c - p``, the dot product ``d · (x(θ) - p)`` equals ``α cos θ + β sin θ + γ`` with, for
``w = x - p`` (taken at ``θ = 0``),

    γ = (a·d)(a·w),   α = d·w - γ,   β = d·(a × w).

Both link shapes below reduce contact to ``α cos θ + β sin θ > t``: with ``A = √(α² + β²)`` and
``φ = atan2(β, α)`` the forbidden angles are the open interval ``(φ - δ, φ + δ)``,
``δ = acos(t/A)``; empty when ``t ≥ A``, the whole circle when ``t < -A``.

* A *point* (link sphere of radius ``ρ`` at ``x``): contact when ``|x(θ) - c| < ρ + r``, that is
  ``t = (|w|² + |d|² - (ρ + r)²) / 2 - γ``.
* A *segment* from the pivot, length ``L``, direction ``u`` (``w = u``): the distance from ``c`` to
  the segment falls as ``d·u`` grows, so contact is ``d·u > s*`` with ``R = ρ + r`` and
  ``s* = √(|d|² - R²)`` when that is ``≤ L``, else ``(|d|² + L² - R²) / (2L)``; no direction
  touches when ``|d| ≥ L + R``; every direction when ``|d| ≤ R``. Then ``t = s* - γ``.

The functions return ``(φ, δ)`` with ``δ = -1`` for "empty" and ``δ = π`` (or more) for "every
angle"; ``φ`` is then meaningless.
"""

from __future__ import annotations

import numpy as np
from numba import njit

EMPTY = -1.0
FULL = 4.0  # > π: the whole circle


@njit(cache=True, inline="always")
def _abg(
    a: np.ndarray, d0: float, d1: float, d2: float, w0: float, w1: float, w2: float
) -> tuple[float, float, float]:
    ad = a[0] * d0 + a[1] * d1 + a[2] * d2
    aw = a[0] * w0 + a[1] * w1 + a[2] * w2
    gamma = ad * aw
    alpha = d0 * w0 + d1 * w1 + d2 * w2 - gamma
    cx = a[1] * w2 - a[2] * w1
    cy = a[2] * w0 - a[0] * w2
    cz = a[0] * w1 - a[1] * w0
    beta = d0 * cx + d1 * cy + d2 * cz
    return alpha, beta, gamma


#: A forbidden interval is reported empty by the ``*_in_range`` functions when it provably stays
#: this far outside the queried range [rad] (far more than the rounding of ``acos`` near ±1,
#: about 1e-8 rad, plus the padding callers add, 1e-9 rad).
RANGE_GAP = 1e-6


@njit(cache=True, inline="always")
def _interval(alpha: float, beta: float, t: float) -> tuple[float, float]:
    amp = np.sqrt(alpha * alpha + beta * beta)
    if t >= amp:
        return 0.0, EMPTY
    if t < -amp or amp < 1e-15:
        return 0.0, FULL
    return np.arctan2(beta, alpha), np.arccos(t / amp)


@njit(cache=True, inline="always")
def interval_in_range(
    alpha: float, beta: float, t: float, cm: float, sm: float, hw: float
) -> tuple[float, float]:
    """:func:`_interval`, or empty when it misses ``[m - hw, m + hw]`` (``cm, sm = cos, sin m``).

    ``α cos θ + β sin θ`` changes by at most ``A = √(α² + β²)`` per radian, so when its value at
    ``m`` plus ``A (hw + RANGE_GAP)`` stays below ``t``, no angle within ``RANGE_GAP`` of the
    range is forbidden: the (padded) interval meets the range in no representative, and callers
    that only use the part inside the range (as :func:`free_piece` does) get the same answer
    without the two inverse trigonometric functions.
    """
    amp = np.sqrt(alpha * alpha + beta * beta)
    if t >= amp:
        return 0.0, EMPTY
    if t < -amp or amp < 1e-15:
        return 0.0, FULL
    if alpha * cm + beta * sm + amp * (hw + RANGE_GAP) < t:
        return 0.0, EMPTY
    return np.arctan2(beta, alpha), np.arccos(t / amp)


@njit(cache=True, inline="always")
def _point_abt(
    p: np.ndarray, a: np.ndarray, x: np.ndarray, rho: float, c: np.ndarray, r: float
) -> tuple[float, float, float]:
    """``(α, β, t)`` of a link sphere at ``x`` against ``(c, r)`` (the module's formulas)."""
    w0, w1, w2 = x[0] - p[0], x[1] - p[1], x[2] - p[2]
    d0, d1, d2 = c[0] - p[0], c[1] - p[1], c[2] - p[2]
    alpha, beta, gamma = _abg(a, d0, d1, d2, w0, w1, w2)
    rr = rho + r
    ww = w0 * w0 + w1 * w1 + w2 * w2
    dd = d0 * d0 + d1 * d1 + d2 * d2
    return alpha, beta, 0.5 * (ww + dd - rr * rr) - gamma


@njit(cache=True, inline="always")
def _segment_abt(
    p: np.ndarray, a: np.ndarray, u: np.ndarray, length: float, rho: float, c: np.ndarray, r: float
) -> tuple[int, float, float, float]:
    """``(case, α, β, t)`` of a capsule from the pivot against ``(c, r)``: ``case`` 1 when every
    direction touches, -1 when none does (then ``α, β, t`` are meaningless), else 0."""
    d0, d1, d2 = c[0] - p[0], c[1] - p[1], c[2] - p[2]
    dd = d0 * d0 + d1 * d1 + d2 * d2
    rr = rho + r
    if dd <= rr * rr:
        return 1, 0.0, 0.0, 0.0
    if np.sqrt(dd) >= length + rr:
        return -1, 0.0, 0.0, 0.0
    s = np.sqrt(dd - rr * rr)
    if s > length:
        s = (dd + length * length - rr * rr) / (2.0 * length)
    alpha, beta, gamma = _abg(a, d0, d1, d2, u[0], u[1], u[2])
    return 0, alpha, beta, s - gamma


@njit(cache=True, inline="always")
def point_interval(
    p: np.ndarray, a: np.ndarray, x: np.ndarray, rho: float, c: np.ndarray, r: float
) -> tuple[float, float]:
    """Forbidden angles of a link sphere at ``x`` (angle 0, radius ``rho``) against ``(c, r)``.

    Args:
        p: Pivot ``(3,)`` [m]. a: Unit axis ``(3,)``. x: Sphere centre at angle 0 ``(3,)`` [m].
        rho: Link sphere radius [m]. c: Obstacle centre ``(3,)`` [m]. r: Obstacle radius [m].

    Returns:
        ``(φ, δ)``: the open interval ``(φ - δ, φ + δ)`` [rad]; ``δ < 0`` when empty, ``δ > π``
        when every angle collides.
    """
    alpha, beta, t = _point_abt(p, a, x, rho, c, r)
    return _interval(alpha, beta, t)


@njit(cache=True, inline="always")
def segment_interval(
    p: np.ndarray, a: np.ndarray, u: np.ndarray, length: float, rho: float, c: np.ndarray, r: float
) -> tuple[float, float]:
    """Forbidden angles of a capsule from the pivot against a sphere ``(c, r)``.

    Args:
        p: Pivot ``(3,)`` [m]. a: Unit axis ``(3,)``. u: Unit direction of the segment at angle 0.
        length: Segment length ``L`` [m]. rho: Capsule radius [m].
        c: Obstacle centre ``(3,)`` [m]. r: Obstacle radius [m].

    Returns:
        ``(φ, δ)`` as :func:`point_interval`.
    """
    case, alpha, beta, t = _segment_abt(p, a, u, length, rho, c, r)
    if case != 0:
        return 0.0, FULL if case > 0 else EMPTY
    return _interval(alpha, beta, t)


@njit(cache=True, inline="always")
def point_interval_in_range(
    p: np.ndarray,
    a: np.ndarray,
    x: np.ndarray,
    rho: float,
    c: np.ndarray,
    r: float,
    cm: float,
    sm: float,
    hw: float,
) -> tuple[float, float]:
    """:func:`point_interval`, reported empty when it misses the range ``[m - hw, m + hw]``.

    ``cm, sm``: ``cos m, sin m`` of the range's middle ``m`` [rad]; ``hw`` its half-width [rad].
    The same ``(φ, δ)`` as :func:`point_interval` whenever it is not reported empty; an interval
    that covers every angle is always reported. See :func:`interval_in_range`.
    """
    alpha, beta, t = _point_abt(p, a, x, rho, c, r)
    return interval_in_range(alpha, beta, t, cm, sm, hw)


@njit(cache=True, inline="always")
def segment_interval_in_range(
    p: np.ndarray,
    a: np.ndarray,
    u: np.ndarray,
    length: float,
    rho: float,
    c: np.ndarray,
    r: float,
    cm: float,
    sm: float,
    hw: float,
) -> tuple[float, float]:
    """:func:`segment_interval`, reported empty when it misses the range (as
    :func:`point_interval_in_range`)."""
    case, alpha, beta, t = _segment_abt(p, a, u, length, rho, c, r)
    if case != 0:
        return 0.0, FULL if case > 0 else EMPTY
    return interval_in_range(alpha, beta, t, cm, sm, hw)


@njit(cache=True)
def free_piece(
    lo: float, hi: float, ref: float, phis: np.ndarray, deltas: np.ndarray, count: int, pad: float
) -> tuple[float, float, bool]:
    """The connected piece of ``[lo, hi]`` minus forbidden intervals that holds ``ref``.

    Args:
        lo, hi: Admissible range [rad], ``lo <= hi``.
        ref: Reference angle [rad] (the joint's angle at the start of the step).
        phis, deltas: Forbidden open intervals ``(φ - δ, φ + δ)``; the first ``count`` are used.
        pad: Extra width added to each interval [rad] (numerical safety).

    Returns:
        ``(plo, phi, ok)``. When ``ref`` itself is forbidden or outside ``[lo, hi]``, ``ok`` is
        False and the piece is the nearest free piece to ``ref`` (``plo > phi`` when none).
    """
    starts = np.empty(3 * count + 1)
    ends = np.empty(3 * count + 1)
    return free_piece_into(lo, hi, ref, phis, deltas, count, pad, starts, ends)


@njit(cache=True, inline="always")
def free_piece_into(
    lo: float,
    hi: float,
    ref: float,
    phis: np.ndarray,
    deltas: np.ndarray,
    count: int,
    pad: float,
    starts: np.ndarray,
    ends: np.ndarray,
) -> tuple[float, float, bool]:
    """:func:`free_piece` with caller-owned scratch ``starts``, ``ends`` (each ``>= 3 count + 1``).

    The pieces of the intervals that meet ``[lo, hi]`` are sorted in place by start (an
    insertion sort: there are few); the order among equal starts does not change the result.
    """
    two_pi = 2.0 * np.pi
    # collect the representatives of the forbidden intervals that meet [lo, hi] (unclipped, so
    # that a clipped end is never mistaken for a free boundary)
    m = 0
    for i in range(count):
        dl = deltas[i]
        if dl < 0.0:
            continue
        if dl >= np.pi:
            return lo, lo - 1.0, False
        s0 = phis[i] - dl - pad
        e0 = phis[i] + dl + pad
        k = np.floor((lo - e0) / two_pi)
        s = s0 + k * two_pi
        e = e0 + k * two_pi
        while s <= hi:
            if e >= lo:
                # insert (s, e) keeping starts[:m] sorted
                pos = m
                while pos > 0 and starts[pos - 1] > s:
                    starts[pos] = starts[pos - 1]
                    ends[pos] = ends[pos - 1]
                    pos -= 1
                starts[pos] = s
                ends[pos] = e
                m += 1
            s += two_pi
            e += two_pi
    if m == 0:
        return lo, hi, lo <= ref <= hi
    # walk the free gaps in order
    best_lo = lo
    best_hi = lo - 1.0
    best_dist = np.inf
    cursor = lo
    for idx in range(m + 1):
        if idx < m:
            gs, ge = cursor, starts[idx]
        else:
            gs, ge = cursor, hi
        if ge >= gs:
            # a free gap [gs, ge]: its ends are ends of padded open intervals, or lo / hi
            if gs <= ref <= ge:
                return gs, ge, True
            dist = gs - ref if ref < gs else ref - ge
            if dist < best_dist:
                best_dist = dist
                best_lo = gs
                best_hi = ge
        if idx < m:
            cursor = max(cursor, ends[idx])
    return best_lo, best_hi, False

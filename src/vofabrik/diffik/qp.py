"""A small dense QP of differential IK, solved exactly by a dual active-set method (compiled).

The problem, in ``x`` of shape ``(n,)``::

    minimise   ½ xᵀ H x + fᵀ x,   H = diag(d) + Jᵀ J   (J of shape (3, n), d > 0)
    subject to lo ≤ x ≤ hi,  G x ≤ h   (G of shape (m, n))

Goldfarb and Idnani's dual method (Math. Programming 27, 1983): start from the unconstrained
minimum, add the most violated constraint, take the step that satisfies it while keeping the
active ones (dropping any whose multiplier would turn negative), and repeat until no constraint
is violated by more than ``tol``. It keeps ``K`` with ``K Kᵀ = H⁻¹`` and the triangular ``R`` of
``Kᵀ N = [R; 0]`` for the active normals ``N``, updated by plane rotations, so each change of the
active set costs ``O(n²)``. Bounds are constraints like the rows (their normals are unit
vectors). When the constraints admit no solution the last iterate is returned (it satisfies the
constraints active at that point); the result is then clamped to the box in any case.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def _hessian_factor(d: np.ndarray, jac: np.ndarray, k: np.ndarray, work: np.ndarray) -> None:
    """Write ``K = L⁻ᵀ`` (upper triangular) into ``k`` for ``H = diag(d) + jacᵀ jac = L Lᵀ``."""
    n = d.shape[0]
    for i in range(n):  # H into work
        for j in range(i + 1):
            acc = jac[0, i] * jac[0, j] + jac[1, i] * jac[1, j] + jac[2, i] * jac[2, j]
            work[i, j] = acc + (d[i] if i == j else 0.0)
    for j in range(n):  # Cholesky, lower triangle of work
        acc = work[j, j]
        for p in range(j):
            acc -= work[j, p] * work[j, p]
        ljj = np.sqrt(max(acc, 1e-300))
        work[j, j] = ljj
        for i in range(j + 1, n):
            acc = work[i, j]
            for p in range(j):
                acc -= work[i, p] * work[j, p]
            work[i, j] = acc / ljj
    for c in range(n):  # L⁻¹ column by column (forward substitution), stored transposed
        for i in range(n):
            if i < c:
                k[c, i] = 0.0
                continue
            acc = 1.0 if i == c else 0.0
            for p in range(c, i):
                acc -= work[i, p] * k[c, p]
            k[c, i] = acc / work[i, i]
    # k now holds L⁻¹ᵀ row-wise as (L⁻¹)ᵀ: k[c, i] = (L⁻¹)[i, c], i.e. K = L⁻ᵀ


@njit(cache=True, inline="always")
def _normal_dot(kind: int, idx: int, g: np.ndarray, v: np.ndarray) -> float:
    """``nᵀ v`` for constraint normal ``n`` (``nᵀ x ≥ b`` form)."""
    if kind == 0:
        acc = 0.0
        for a in range(v.shape[0]):
            acc -= g[idx, a] * v[a]
        return acc
    if kind == 1:
        return v[idx]
    return -v[idx]


# Kept whole: one active-set loop (add a violated row, drop rows until it is feasible).
@njit(cache=True)
def solve(
    d: np.ndarray,
    jac: np.ndarray,
    f: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    g: np.ndarray,
    h: np.ndarray,
    m: int,
    max_iter: int,
    tol: float,
) -> tuple[np.ndarray, int]:
    """The QP's solution ``x`` ``(n,)`` and the active-set changes made.

    Only the first ``m`` rows of ``g`` ``(≥ m, n)`` and ``h`` are constraints. Constraint ``c``
    is row ``c`` for ``c < m``, ``x ≥ lo`` for ``m ≤ c < m + n`` and ``x ≤ hi`` after that.
    """
    n = d.shape[0]
    total = m + 2 * n
    k = np.empty((n, n))
    work = np.empty((n, n))
    _hessian_factor(d, jac, k, work)
    # x = −K Kᵀ f
    kf = np.empty(n)
    for c in range(n):
        acc = 0.0
        for i in range(n):
            acc += k[i, c] * f[i]
        kf[c] = acc
    x = np.empty(n)
    for i in range(n):
        acc = 0.0
        for c in range(n):
            acc += k[i, c] * kf[c]
        x[i] = -acc
    r = np.zeros((n, n))
    active = np.empty(n, dtype=np.int64)
    u = np.zeros(n + 1)
    is_active = np.zeros(total, dtype=np.bool_)
    dv = np.empty(n)
    z = np.empty(n)
    rv = np.empty(n)
    nv = np.empty(n)
    q = 0
    changes = 0
    while changes < max_iter:
        # the most violated constraint
        worst = -tol
        p = -1
        for c in range(total):
            if is_active[c]:
                continue
            if c < m:
                s = _normal_dot(0, c, g, x) + h[c]
            elif c < m + n:
                s = x[c - m] - lo[c - m]
            else:
                s = hi[c - m - n] - x[c - m - n]
            if s < worst:
                worst, p = s, c
        if p < 0:
            break
        kind = 0 if p < m else (1 if p < m + n else 2)
        idx = p if kind == 0 else (p - m if kind == 1 else p - m - n)
        bp = -h[idx] if kind == 0 else (lo[idx] if kind == 1 else -hi[idx])
        for a in range(n):
            nv[a] = 0.0
        if kind == 0:
            for a in range(n):
                nv[a] = -g[idx, a]
        elif kind == 1:
            nv[idx] = 1.0
        else:
            nv[idx] = -1.0
        u_plus = 0.0
        added = False
        while not added and changes < max_iter:
            s_p = -bp
            for a in range(n):
                s_p += nv[a] * x[a]
            for c in range(n):  # d = Kᵀ n
                acc = 0.0
                for i in range(n):
                    acc += k[i, c] * nv[i]
                dv[c] = acc
            for i in range(n):  # z = K₂ d₂
                acc = 0.0
                for c in range(q, n):
                    acc += k[i, c] * dv[c]
                z[i] = acc
            for j in range(q - 1, -1, -1):  # r = R⁻¹ d₁
                acc = dv[j]
                for c in range(j + 1, q):
                    acc -= r[j, c] * rv[c]
                rv[j] = acc / r[j, j]
            t1 = np.inf
            drop = -1
            for j in range(q):
                if rv[j] > 0.0 and u[j] / rv[j] < t1:
                    t1 = u[j] / rv[j]
                    drop = j
            zn = 0.0
            for a in range(n):
                zn += z[a] * nv[a]
            t2 = np.inf
            if zn > 1e-14:
                t2 = -s_p / zn
            t = min(t1, t2)
            if t == np.inf:
                return _feasible(x, lo, hi, g, h, m), changes  # no solution: keep the last iterate
            if t2 < np.inf:
                for a in range(n):
                    x[a] += t * z[a]
            for j in range(q):
                u[j] -= t * rv[j]
            u_plus += t
            changes += 1
            if t2 <= t1:
                # add p: rotate d's tail into its q-th entry, columns of K alike
                for j in range(n - 1, q, -1):
                    a0, b0 = dv[j - 1], dv[j]
                    hyp = np.sqrt(a0 * a0 + b0 * b0)
                    if hyp == 0.0:
                        continue
                    cc, ss = a0 / hyp, b0 / hyp
                    dv[j - 1], dv[j] = hyp, 0.0
                    for i in range(n):
                        k0, k1 = k[i, j - 1], k[i, j]
                        k[i, j - 1] = cc * k0 + ss * k1
                        k[i, j] = -ss * k0 + cc * k1
                if q < n and abs(dv[q]) > 1e-12:
                    for j in range(q + 1):
                        r[j, q] = dv[j]
                    active[q] = p
                    u[q] = u_plus
                    is_active[p] = True
                    q += 1
                added = True
            else:
                # drop the active constraint whose multiplier reached zero
                is_active[active[drop]] = False
                for c in range(drop, q - 1):
                    active[c] = active[c + 1]
                    u[c] = u[c + 1]
                    for j in range(n):
                        r[j, c] = r[j, c + 1]
                for j in range(n):
                    r[j, q - 1] = 0.0
                q -= 1
                for j in range(drop, q):
                    a0, b0 = r[j, j], r[j + 1, j]
                    hyp = np.sqrt(a0 * a0 + b0 * b0)
                    if hyp == 0.0:
                        continue
                    cc, ss = a0 / hyp, b0 / hyp
                    for c in range(j, q):
                        r0, r1 = r[j, c], r[j + 1, c]
                        r[j, c] = cc * r0 + ss * r1
                        r[j + 1, c] = -ss * r0 + cc * r1
                    for i in range(n):
                        k0, k1 = k[i, j], k[i, j + 1]
                        k[i, j] = cc * k0 + ss * k1
                        k[i, j + 1] = -ss * k0 + cc * k1
    return _feasible(x, lo, hi, g, h, m), changes


#: Violation of a row left by the solver's tolerance [the rows' units: m], not shortened away.
SLACK = 1e-7


@njit(cache=True, inline="always")
def _feasible(
    x: np.ndarray, lo: np.ndarray, hi: np.ndarray, g: np.ndarray, h: np.ndarray, m: int
) -> np.ndarray:
    """``x`` clamped to the box, then shortened towards 0 until no row with ``h ≥ 0`` (which 0
    satisfies) is violated by more than :data:`SLACK`: a no-op for a solution, a safe answer for
    a run cut off or without a solution (a row with ``h < 0`` asks for a motion that 0 does not
    make, so shortening cannot serve it)."""
    for j in range(x.shape[0]):
        x[j] = min(hi[j], max(lo[j], x[j]))
    scale = 1.0
    for i in range(m):
        acc = 0.0
        for a in range(x.shape[0]):
            acc += g[i, a] * x[a]
        if h[i] >= 0.0 and acc > h[i] + SLACK:
            scale = min(scale, (h[i] + SLACK) / acc)
    if scale < 1.0:
        for j in range(x.shape[0]):
            x[j] *= scale
    return x

"""Link pairs in contact at every configuration of a seeded sample (MoveIt's "Always" pairs).

Without an SRDF, such pairs are allowed collisions (never checked): no configuration could clear
them, so checking them would refuse every start. A pair that is clear in at least one sampled
configuration stays checked; only an SRDF may disable it. Contact is judged on the robot's
capsules (the cover the solver plans with): two links are in contact when some pair of their
capsules on frames two or more apart is at distance zero or less. The forward kinematics and the
capsule distances here are plain NumPy, apart from the solver's.
"""

from __future__ import annotations

import warnings

import numpy as np

from vofabrik.errors import AllowedCollisionWarning
from vofabrik.robot.allowed import ALWAYS, AllowedCollision

#: Configurations sampled, uniform within the limits (continuous joints within ±π).
SAMPLES = 1000
#: The sample's seed.
SEED = 20261222


def _rotations(axis: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Rotations about unit ``axis`` by each angle of ``theta`` ``(s,)``, ``(s, 3, 3)``."""
    x, y, z = axis
    c, s = np.cos(theta), np.sin(theta)
    v = 1.0 - c
    R = np.empty((len(theta), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = c + x * x * v, x * y * v - z * s, x * z * v + y * s
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = y * x * v + z * s, c + y * y * v, y * z * v - x * s
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = z * x * v - y * s, z * y * v + x * s, c + z * z * v
    return R


def frames_batch(origins: np.ndarray, axes: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Frames ``0 .. n + 1`` (see :mod:`vofabrik.robot.kinematics`) for each row of ``q``
    ``(s, n)``: ``(s, n + 2, 4, 4)``."""
    s, n = q.shape
    F = np.zeros((s, n + 2, 4, 4))
    F[:, 0] = np.eye(4)
    for j in range(n):
        T = F[:, j] @ origins[j]
        J = np.zeros((s, 4, 4))
        J[:, :3, :3] = _rotations(axes[j], q[:, j])
        J[:, 3, 3] = 1.0
        F[:, j + 1] = T @ J
    F[:, n + 1] = F[:, n] @ origins[n]
    return F


def segment_distances(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distances between segments ``p1``-``q1`` and ``p2``-``q2`` (arrays ``(..., 3)``), by the
    clamped closest points of the two lines (Ericson, *Real-Time Collision Detection* 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    tiny = 1e-18
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > tiny, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > tiny, (b * s + f) / e, 0.0)
        t_c = np.clip(t, 0.0, 1.0)
        # t clamped (or the second segment a point): s again for the clamped t
        again = ((t != t_c) | (e <= tiny)) & (a > tiny)
        s = np.where(again, np.clip((b * t_c - c) / a, 0.0, 1.0), s)
        s = np.where(a > tiny, s, 0.0)
    t = t_c
    c1 = p1 + s[..., None] * d1
    c2 = p2 + t[..., None] * d2
    return np.linalg.norm(c1 - c2, axis=-1)


def _samples(lower: np.ndarray, upper: np.ndarray, count: int) -> np.ndarray:
    lo = np.where(np.isfinite(lower), lower, -np.pi)
    hi = np.where(np.isfinite(upper), upper, np.pi)
    return np.random.default_rng(SEED).uniform(lo, hi, size=(count, len(lo)))


def link_distances(
    origins: np.ndarray,
    axes: np.ndarray,
    capsules,
    q: np.ndarray,
    pairs: list[tuple[str, str]],
) -> np.ndarray:
    """Per configuration of ``q`` ``(s, n)`` and link pair, the smallest surface distance of
    their capsules on frames two or more apart, ``(s, len(pairs))`` [m]."""
    fr = capsules.frame
    links = capsules.link or tuple(str(f) for f in fr)
    index = {p: j for j, p in enumerate(pairs)}
    ci, ck, owner = [], [], []
    for i in range(len(links)):
        for k in range(i + 1, len(links)):
            j = index.get(tuple(sorted((links[i], links[k]))), -1)
            if j >= 0 and abs(int(fr[i]) - int(fr[k])) > 1:
                ci.append(i)
                ck.append(k)
                owner.append(j)
    out = np.full((len(q), len(pairs)), np.inf)
    if not ci:
        return out
    Ff = frames_batch(origins, axes, q)[:, fr]
    R, t = Ff[..., :3, :3], Ff[..., :3, 3]
    a = np.einsum("smij,mj->smi", R, capsules.a) + t
    b = np.einsum("smij,mj->smi", R, capsules.b) + t
    i_, k_ = np.array(ci), np.array(ck)
    d = segment_distances(a[:, i_], b[:, i_], a[:, k_], b[:, k_])
    d -= capsules.radius[i_] + capsules.radius[k_]
    for col, j in enumerate(owner):
        out[:, j] = np.minimum(out[:, j], d[:, col])
    return out


def candidate_pairs(capsules) -> list[tuple[str, str]]:
    """The link pairs with some capsule pair on frames two or more apart (sorted names)."""
    links = capsules.link
    fr = capsules.frame
    seen: set[tuple[str, str]] = set()
    for i in range(len(links)):
        for k in range(i + 1, len(links)):
            if links[i] != links[k] and abs(int(fr[i]) - int(fr[k])) > 1:
                seen.add(tuple(sorted((links[i], links[k]))))
    return sorted(seen)


def always_in_contact(
    origins: np.ndarray,
    axes: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    capsules,
    samples: int = SAMPLES,
) -> tuple[AllowedCollision, ...]:
    """The link pairs in contact at every one of ``samples`` seeded configurations, with
    reason :data:`vofabrik.robot.allowed.ALWAYS`."""
    pairs = candidate_pairs(capsules)
    if not pairs or len(axes) == 0:
        return ()
    q = _samples(lower, upper, samples)
    first = min(32, samples)  # most pairs part in the first few configurations
    d = link_distances(origins, axes, capsules, q[:first], pairs)
    pairs = [p for p, col in zip(pairs, d.T) if np.all(col <= 0.0)]
    if pairs and samples > first:
        d = link_distances(origins, axes, capsules, q[first:], pairs)
        pairs = [p for p, col in zip(pairs, d.T) if np.all(col <= 0.0)]
    return tuple(AllowedCollision(a, b, ALWAYS) for a, b in pairs)


def pair_ranges(
    origins: np.ndarray,
    axes: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    capsules,
    samples: int = SAMPLES,
) -> dict[tuple[str, str], tuple[float, float]]:
    """Per candidate link pair (:func:`candidate_pairs`), the least and the largest distance of
    their capsules over ``samples`` seeded configurations [m] (for ``vofabrik srdf``)."""
    pairs = candidate_pairs(capsules)
    if not pairs or len(axes) == 0:
        return {}
    q = _samples(lower, upper, samples)
    lo = np.full(len(pairs), np.inf)
    hi = np.full(len(pairs), -np.inf)
    for k in range(0, samples, 250):  # in chunks, to bound the memory
        d = link_distances(origins, axes, capsules, q[k : k + 250], pairs)
        lo, hi = np.minimum(lo, d.min(axis=0)), np.maximum(hi, d.max(axis=0))
    return {p: (float(a), float(b)) for p, a, b in zip(pairs, lo, hi)}


def report(robot: str, pairs: tuple[AllowedCollision, ...]) -> None:
    """Warn that ``pairs`` were found always in contact and are not checked."""
    shown = ", ".join(f"{p.link1!r}-{p.link2!r}" for p in pairs)
    warnings.warn(
        f"robot {robot!r}: no SRDF given; {len(pairs)} link pair(s) are in contact at every one "
        f"of {SAMPLES} sampled configurations and are not checked for self-collision: {shown}. "
        "Pass srdf= (scene key srdf:) to choose the allowed pairs; `vofabrik srdf` writes one "
        "to review.",
        AllowedCollisionWarning,
        stacklevel=4,
    )

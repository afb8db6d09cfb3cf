"""Independent distances with FCL (through ``coal``): shares no code with vofabrik's solver."""

from __future__ import annotations

import numpy as np

coal = __import__("pytest").importorskip("coal")


def _capsule(a: np.ndarray, b: np.ndarray, r: float):
    """A coal capsule along segment a-b, and its placement."""
    d = b - a
    length = float(np.linalg.norm(d))
    geom = coal.Capsule(float(r), length)
    T = coal.Transform3s()
    z = np.array([0.0, 0.0, 1.0])
    if length > 1e-12:
        u = d / length
        v = np.cross(z, u)
        s, c = np.linalg.norm(v), float(z @ u)
        if s < 1e-12:
            R = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        else:
            k = v / s
            K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            R = np.eye(3) + s * K + (1 - c) * K @ K
        T.setRotation(R)
    T.setTranslation((a + b) / 2.0)
    return geom, T


def capsule_distance(a1, b1, r1, a2, b2, r2) -> float:
    g1, t1 = _capsule(np.asarray(a1, float), np.asarray(b1, float), r1)
    g2, t2 = _capsule(np.asarray(a2, float), np.asarray(b2, float), r2)
    return float(coal.distance(g1, t1, g2, t2, coal.DistanceRequest(), coal.DistanceResult()))


def self_clearance(robot, q) -> float:
    """Smallest FCL distance between capsules of links that are not adjacent in the chain."""
    a, b, r = robot.capsules_world(q)
    frames = robot.capsules.frame
    best = np.inf
    for i in range(len(r)):
        for j in range(i + 1, len(r)):
            if abs(int(frames[i]) - int(frames[j])) <= 1:
                continue
            best = min(best, capsule_distance(a[i], b[i], r[i], a[j], b[j], r[j]))
    return best

"""The straight-chain test and the bent seed (vofabrik.seed)."""

from __future__ import annotations

import numpy as np

from vofabrik import robots, seed
from vofabrik.safety import gather_spheres


def _line_points(n: int, rng: np.random.Generator) -> np.ndarray:
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    s = np.cumsum(rng.uniform(0.05, 0.2, size=n + 1))
    return rng.normal(size=3) + s[:, None] * u


def _reference(points: np.ndarray) -> bool:
    """The definition, in plain numpy: every node within 1e-6 of the length off the line."""
    base, tip = points[0], points[-1]
    length = np.linalg.norm(tip - base)
    if length < 1e-9:
        return False
    u = (tip - base) / length
    rel = points - base
    off = rel - np.outer(rel @ u, u)
    return bool(np.max(np.linalg.norm(off, axis=1)) <= 1e-6 * length)


def test_straight_line_agrees_with_its_definition() -> None:
    rng = np.random.default_rng(7)
    for k in range(300):
        p = _line_points(int(rng.integers(2, 30)), rng)
        length = np.linalg.norm(p[-1] - p[0])
        if k % 3:  # push one node off the line, by 0.1x to 10x the tolerance
            j = int(rng.integers(1, len(p) - 1))
            d = rng.normal(size=3)
            p[j] += d / np.linalg.norm(d) * length * 1e-6 * 10 ** rng.uniform(-1, 1)
        got = seed.straight_line(p)
        assert (got is not None) == _reference(p), k
        if got is not None:
            base, u, n = got
            np.testing.assert_allclose(base, p[0])
            np.testing.assert_allclose(u * n, p[-1] - p[0], atol=1e-12)


def test_straight_line_of_a_point_is_none() -> None:
    assert seed.straight_line(np.zeros((5, 3))) is None


def test_the_straight_float_arm_is_a_line_and_a_bent_one_is_not() -> None:
    r = robots.float_arm()
    q = np.zeros(r.n_joints)
    assert seed.straight_line(r.forward_kinematics(q)) is not None
    q[3] = 0.01
    assert seed.straight_line(r.forward_kinematics(q)) is None


def test_gather_spheres_is_fancy_indexing() -> None:
    rng = np.random.default_rng(3)
    c, r, v = rng.normal(size=(50, 3)), rng.uniform(size=50), rng.normal(size=(50, 3))
    idx = np.sort(rng.choice(50, size=17, replace=False)).astype(np.int64)
    gc, gr, gv = gather_spheres(idx, c, r, v)
    assert np.array_equal(gc, c[idx]) and np.array_equal(gr, r[idx]) and np.array_equal(gv, v[idx])
    e = gather_spheres(np.zeros(0, dtype=np.int64), c, r, v)
    assert [x.shape for x in e] == [(0, 3), (0,), (0, 3)]

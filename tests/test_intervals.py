"""The closed-form forbidden interval against brute-force sampling of the joint angle."""

from __future__ import annotations

import numpy as np
import pytest

from vofabrik.geometry.distance import point_segment
from vofabrik.geometry.intervals import free_piece, point_interval, segment_interval
from vofabrik.robot.kinematics import rotation


def _forbidden(phi: float, delta: float, theta: np.ndarray) -> np.ndarray:
    if delta < 0:
        return np.zeros(theta.shape, dtype=bool)
    if delta > np.pi:
        return np.ones(theta.shape, dtype=bool)
    d = np.angle(np.exp(1j * (theta - phi)))
    return np.abs(d) < delta


def _random_case(rng):
    p = rng.normal(size=3)
    a = rng.normal(size=3)
    a /= np.linalg.norm(a)
    c = p + rng.normal(size=3) * 0.3
    return p, a, c, float(rng.uniform(0.01, 0.15)), float(rng.uniform(0.0, 0.1))


@pytest.mark.parametrize("seed", range(200))
def test_point_interval_matches_sampling(seed):
    rng = np.random.default_rng(seed)
    p, a, c, r, rho = _random_case(rng)
    x = p + rng.normal(size=3) * 0.3
    phi, delta = point_interval(p, a, x, rho, c, r)
    theta = np.linspace(-np.pi, np.pi, 721)
    dist = np.array([np.linalg.norm(p + rotation(a, t) @ (x - p) - c) for t in theta])
    truth = dist < rho + r
    got = _forbidden(phi, delta, theta)
    # agree everywhere except within a sampling step of the interval's ends
    near_edge = np.abs(dist - (rho + r)) < 1e-2 * (1 + np.linalg.norm(x - p))
    assert np.all((got == truth) | near_edge)


@pytest.mark.parametrize("seed", range(200))
def test_segment_interval_matches_sampling(seed):
    rng = np.random.default_rng(1000 + seed)
    p, a, c, r, rho = _random_case(rng)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    length = float(rng.uniform(0.05, 0.4))
    phi, delta = segment_interval(p, a, u, length, rho, c, r)
    theta = np.linspace(-np.pi, np.pi, 721)
    dist = np.array([point_segment(c, p, p + length * (rotation(a, t) @ u)) for t in theta])
    truth = dist < rho + r
    got = _forbidden(phi, delta, theta)
    near_edge = np.abs(dist - (rho + r)) < 1e-2 * (1 + length)
    assert np.all((got == truth) | near_edge)


def test_free_piece_holds_ref_and_excludes_intervals():
    phis = np.array([1.0, -1.0, 3.0])
    deltas = np.array([0.2, 0.1, 0.5])
    lo, hi, ok = free_piece(-2.0, 2.0, 0.0, phis, deltas, 3, 0.0)
    assert ok and lo == pytest.approx(-0.9) and hi == pytest.approx(0.8)
    # ref inside a forbidden interval: the nearest free piece, flagged
    lo, hi, ok = free_piece(-2.0, 2.0, 1.05, phis, deltas, 3, 0.0)
    assert not ok and lo == pytest.approx(1.2) and hi == pytest.approx(2.0)
    # an interval clipped by the range end is never taken for a free end
    lo, hi, ok = free_piece(0.5, 0.9, 0.9, np.array([1.0]), np.array([0.3]), 1, 0.0)
    assert not ok or hi < 0.7
    # wrapped representative: forbidden around ±pi seen from the range [2.5, 4]
    lo, hi, ok = free_piece(2.5, 4.0, 2.6, np.array([-np.pi]), np.array([0.4]), 1, 0.0)
    assert ok and hi == pytest.approx(np.pi - 0.4)
    # the whole circle
    lo, hi, ok = free_piece(-1, 1, 0.0, np.array([0.0]), np.array([4.0]), 1, 0.0)
    assert lo > hi and not ok

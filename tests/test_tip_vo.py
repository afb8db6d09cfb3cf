"""The tip's velocity obstacle: the first admissible candidate, found without sorting them all."""

from __future__ import annotations

import numpy as np

from vofabrik.planning import tip_vo


def _case(rng):
    """A tip at the origin, a preferred velocity and spheres about its path, some moving."""
    v_pref = rng.normal(0.0, 1.0, 3)
    v_pref *= rng.uniform(0.05, 0.3) / np.linalg.norm(v_pref)
    k = int(rng.integers(0, 12))
    centers = rng.normal(0.0, 0.06, (k, 3)) + v_pref * 0.2 * rng.uniform(0.3, 1.5, (k, 1))
    radii = rng.uniform(0.005, 0.04, k)
    velocities = np.where(rng.random((k, 1)) < 0.3, rng.normal(0.0, 0.1, (k, 3)), 0.0)
    return v_pref, centers, radii, velocities


def _rank(v, v_pref):
    """The place of candidate ``v`` in the full, stably sorted candidate list.

    The list is ``choose_velocities``' own with no spheres (every candidate admissible), so it
    comes from the kernels' arithmetic: the candidates scale with ``|v_pref|``, and a norm taken
    here by NumPy (a BLAS dot product, which rounds otherwise on some CPUs) would make them
    differ from the kernels' in the last bits.
    """
    none = np.zeros((0, 3))
    count = len(tip_vo.DIRECTIONS) * len(tip_vo.SPEEDS)
    args = (np.zeros(3), v_pref, tip_vo.DIRECTIONS, tip_vo.SPEEDS, none, none, np.zeros(0))
    ranked = tip_vo.choose_velocities(*args, 0.0, 1.0, count)
    assert len(ranked) == count
    return int(np.flatnonzero((ranked == v).all(axis=1))[0])


def test_the_first_velocity_is_the_sorted_list_s_first_admissible_one():
    """``first_velocity`` picks the cheapest candidates one by one before it sorts the rest
    (``tip_vo._PICKED``); its answer is the first row of ``choose_velocities``, which sorts them
    all, whether that candidate comes early or late in the order (both happen below); and the
    tip's path at that velocity keeps the inflated spheres' distance at 201 sampled instants."""
    rng = np.random.default_rng(3)
    tip, inflate, horizon = np.zeros(3), 0.03, 0.2
    ranks = []
    for _ in range(400):
        v_pref, c, r, vel = _case(rng)
        args = (tip, v_pref, tip_vo.DIRECTIONS, tip_vo.SPEEDS, c, vel, r, inflate, horizon)
        first = tip_vo.first_velocity(*args)
        full = tip_vo.choose_velocities(*args, 1)
        assert first.shape == full.shape
        if len(first) == 0:
            continue
        assert np.array_equal(first[0], full[0])
        ranks.append(_rank(first[0], v_pref))
        s = np.linspace(0.0, horizon, 201)[:, None, None]
        tip_path = first[0] * s  # (201, 1, 3)
        gap = np.linalg.norm(tip_path - (c + vel * s), axis=2) - (r + inflate)
        assert gap.size == 0 or gap.min() >= -1e-12
    assert min(ranks) == 0 and max(ranks) > tip_vo._PICKED

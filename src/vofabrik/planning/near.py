"""The step's near spheres, reused across steps while the arm stays close to where it was.

Each planning step asks for the spheres within :data:`vofabrik.planning.settings.NEAR` of the arm
(the IK's obstacles, the tip's velocity obstacle, the motion check's candidates). A grid query
answers it (:func:`vofabrik.safety.configuration.near_spheres_grid`), but the arm moves a few
centimetres a step while the query looks 0.3 m around it. So the query is made once with a wider
distance, ``distance + pad``, at a reference configuration, and each later step filters that
superset with the exact test at its own configuration, for as long as no capsule's end points have
moved more than ``pad`` from their reference places.

Why the filter gives the same set as a fresh query: a point of a capsule's axis segment moves by
at most the larger of its end points' displacements (it is their convex combination), so a
sphere within ``distance`` of a capsule now was within ``distance + pad`` of it at the reference,
hence is in the superset; the filter then applies the query's own exact test (the same
expression), and the superset is sorted, so the result is the same array, element for element.
Static spheres only (a moving sphere's distance changes with time too).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from vofabrik.geometry.sweep import bounding, keep_marked, mark_near, rows
from vofabrik.robot.kinematics import frames, transform_points

#: Extra distance of the superset query [m]: the arm may move this far before a new query.
PAD = 0.06
#: Rounding allowance on the displacement test [m].
_SLACK = 1e-9


@njit(cache=True)
def capsule_segments(origins, axes, cap_frame, cap_a, cap_b, q):
    """The capsules' axis end points at ``q``: ``(a, b)``, each ``(m, 3)`` [m]."""
    F = frames(origins, axes, q)
    return transform_points(F, cap_frame, cap_a), transform_points(F, cap_frame, cap_b)


@njit(cache=True)
def filter_superset(
    origins, axes, cap_frame, cap_a, cap_b, cap_r, q, obs_c, obs_r, distance, ref_a, ref_b, sup, pad
):
    """The spheres of ``sup`` (sorted indices) within ``distance`` [m] of the arm at ``q``.

    ``ref_a``, ``ref_b``: the capsules' end points where ``sup`` was found with ``distance +
    pad``. Returns ``(indices, valid)``; ``valid`` is False (and the indices empty) when some
    capsule end point has moved more than ``pad`` from its reference, so ``sup`` may miss one.
    """
    F = frames(origins, axes, q)
    a = transform_points(F, cap_frame, cap_a)
    b = transform_points(F, cap_frame, cap_b)
    m = cap_r.shape[0]
    lim2 = (pad - _SLACK) ** 2
    for i in range(m):
        da = 0.0
        db = 0.0
        for r in range(3):
            da += (a[i, r] - ref_a[i, r]) ** 2
            db += (b[i, r] - ref_b[i, r]) ** 2
        if da > lim2 or db > lim2:
            return np.empty(0, dtype=np.int64), False
    mids, reach = bounding(a, b, cap_r, distance)  # as in the grid query
    n = sup.shape[0]
    keep = np.empty(n, dtype=np.int64)
    xs, ys, zs, rs = rows(obs_c, obs_r, sup)
    hit = np.zeros(n, dtype=np.bool_)
    first_s, last_s = np.zeros(m, dtype=np.int64), np.full(m, n, dtype=np.int64)
    mark_near(xs, ys, zs, rs, a, b, cap_r, distance, hit, first_s, last_s)  # the candidates
    count = keep_marked(a, b, cap_r, mids, reach, obs_c, obs_r, distance, sup, hit, keep)
    return keep[:count], True

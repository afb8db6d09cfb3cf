"""Allowed collisions: the link pairs never checked against each other, and the capsule masks.

Two capsules are checked against each other unless they ride on the same or adjacent frames
(see :mod:`vofabrik.robot.kinematics`: a link touches its parent at their joint, and links
joined by fixed joints share a frame) or their links form an *allowed* pair: one of an SRDF's
``<disable_collisions>`` (MoveIt's convention), or, without an SRDF, a pair found in contact at
every configuration of a seeded sample (:mod:`vofabrik.robot.contact_sample`).

The result is one boolean array, :func:`self_check_mask`, ``(m, m)`` over the robot's capsules
(``Robot.self_check``); every self-collision loop of the solver and its checks reads it (the
IK through :attr:`vofabrik.robot.collision_model.CollisionModel.cover_check`, its image on the
IK's link items and cover spheres).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

#: ``AllowedCollision.reason`` of a pair found in contact at every sampled configuration
#: (MoveIt's setup assistant calls such pairs "Always").
ALWAYS = "Always"


@dataclass(frozen=True)
class AllowedCollision:
    """A pair of links whose collision is never checked (order of the two does not matter).

    Attributes:
        link1: One link's name.
        link2: The other's.
        reason: Why: the SRDF's ``reason`` attribute (``Adjacent``, ``Never``, ``Default``,
            ``Always``, ...), or :data:`ALWAYS` for a pair found in contact in every sample.
    """

    link1: str
    link2: str
    reason: str = ""

    @property
    def key(self) -> frozenset[str]:
        """The unordered pair of names."""
        return frozenset((self.link1, self.link2))


def self_check_mask(
    frame: np.ndarray, links: Iterable[str], allowed: Iterable[AllowedCollision]
) -> np.ndarray:
    """Which capsule pairs are checked for self-collision, ``(m, m)`` bool, symmetric.

    Args:
        frame: Frame index of each capsule ``(m,)``.
        links: Link name of each capsule (``m`` names).
        allowed: The allowed pairs of links.

    Returns:
        ``mask[i, k]`` True when capsules ``i`` and ``k`` are checked: their frames differ by
        two or more and their links are not an allowed pair. The diagonal is False.
    """
    frame = np.asarray(frame, dtype=np.int64)
    names = list(links)
    mask = np.abs(frame[:, None] - frame[None, :]) > 1
    keys = {a.key for a in allowed}
    if keys:
        for i, k in np.argwhere(mask):
            if frozenset((names[i], names[k])) in keys:
                mask[i, k] = False
    mask.setflags(write=False)
    return mask


def checked_pairs(mask: np.ndarray) -> np.ndarray:
    """The checked pairs of ``mask`` (:func:`self_check_mask`) as rows ``(i, k)``, ``i < k``,
    in row-major order (the order of a loop over ``i``, then ``k > i``), ``(p, 2)`` int64."""
    out = np.argwhere(np.triu(mask, 1)).astype(np.int64)
    out.setflags(write=False)
    return out

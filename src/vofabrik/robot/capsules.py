"""Link collision geometry: capsules fixed in link frames."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vofabrik.errors import InvalidInputError


def frozen(a: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """A read-only copy of ``a`` as ``dtype``."""
    out: np.ndarray = np.array(a, dtype=dtype, copy=True)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class LinkCapsules:
    """Link collision geometry: capsules fixed in link frames (:attr:`vofabrik.Robot.capsules`).

    Not to be confused with :class:`vofabrik.Capsule`, an obstacle of a scene.

    Attributes:
        frame: Frame index of each capsule (see :mod:`vofabrik.robot.kinematics`), shape ``(m,)``.
        a: First segment end in its frame [m], shape ``(m, 3)``.
        b: Second segment end in its frame [m], shape ``(m, 3)``.
        radius: Capsule radius [m], shape ``(m,)``.
        link: The link each capsule belongs to (``m`` names); empty when not known, and then
            each capsule counts as the link of its frame (``Robot.capsule_links``).
    """

    frame: np.ndarray
    a: np.ndarray
    b: np.ndarray
    radius: np.ndarray
    link: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "frame", frozen(self.frame, np.int64))
        for name in ("a", "b", "radius"):
            object.__setattr__(self, name, frozen(getattr(self, name)))
        object.__setattr__(self, "link", tuple(self.link))
        if self.link and len(self.link) != len(self.frame):
            raise InvalidInputError(
                "link", self.link, f"expected {len(self.frame)} names, one per capsule"
            )

    def __len__(self) -> int:
        return int(self.frame.shape[0])


#: Deprecated alias of :class:`LinkCapsules`, the former name (it clashed with the obstacle
#: :class:`vofabrik.Capsule`); use ``LinkCapsules`` in new code.
Capsules = LinkCapsules

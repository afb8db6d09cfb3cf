"""The robot model: an immutable serial chain of revolute joints with capsule link geometry."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from vofabrik.errors import InvalidInputError, JointLimitError, UnknownNameError
from vofabrik.robot import kinematics
from vofabrik.robot.allowed import AllowedCollision, checked_pairs, self_check_mask
from vofabrik.robot.capsules import LinkCapsules, frozen
from vofabrik.robot.mesh_cover import MeshCover


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial chain of ``n`` revolute joints from a base link to a tip.

    Build one with :meth:`from_urdf`, :meth:`from_urdf_string` or the functions in
    :mod:`vofabrik.robot.robots`. The model is immutable; a configuration is a separate array ``q``
    of shape ``(n,)`` in [rad].

    Attributes:
        name: Robot name from the URDF.
        joint_names: The ``n`` actuated joints, base to tip.
        link_names: ``n + 2`` names: the base link, each joint's child link, then the tip link.
        origins: Fixed transforms, shape ``(n + 1, 4, 4)``; see :mod:`vofabrik.robot.kinematics`.
        axes: Unit joint axes in their joint frames, shape ``(n, 3)``.
        lower: Lower joint limits [rad], shape ``(n,)``; ``-inf`` for continuous joints.
        upper: Upper joint limits [rad], shape ``(n,)``; ``+inf`` for continuous joints.
        velocity: Joint speed limits [rad/s], shape ``(n,)``; ``+inf`` where the URDF gives none.
        capsules: Collision geometry of the links.
        homes: Named configurations, e.g. ``"extended"`` and ``"wrapped"`` for the built-ins.
        link_frames: Every link on the chain (fixed ones included) and the frame index it rides
            on (see :mod:`vofabrik.robot.kinematics`).
        urdf: The URDF text the chain was read from (used by the independent check).
        allowed_collisions: Link pairs never checked against each other (an SRDF's
            ``<disable_collisions>``, or the pairs in contact at every sampled configuration;
            see :mod:`vofabrik.robot.allowed`).
        mesh_paths: Each mesh file name of the URDF's collision shapes, as written there, and
            the file it resolved to (used by the independent check).
        mesh_covers: ``(link, mesh file name, cover)`` for each mesh shape of the chain's
            links: the capsules fitted to it and how tight they are
            (:class:`vofabrik.robot.mesh_cover.MeshCover`).
        self_check: Which capsule pairs are checked for self-collision, ``(m, m)`` bool
            (derived; :func:`vofabrik.robot.allowed.self_check_mask`). Every self-collision
            test of the solver and its checks reads this mask.
    """

    name: str
    joint_names: tuple[str, ...]
    link_names: tuple[str, ...]
    origins: np.ndarray
    axes: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    capsules: LinkCapsules
    homes: Mapping[str, np.ndarray] = field(default_factory=dict)
    link_frames: Mapping[str, int] = field(default_factory=dict)
    urdf: str = field(default="", repr=False)
    allowed_collisions: tuple[AllowedCollision, ...] = ()
    mesh_paths: Mapping[str, str] = field(default_factory=dict, repr=False)
    mesh_covers: tuple[tuple[str, str, MeshCover], ...] = field(default=(), repr=False)
    self_check: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("origins", "axes", "lower", "upper", "velocity"):
            object.__setattr__(self, name, frozen(getattr(self, name)))
        homes = {k: frozen(v) for k, v in self.homes.items()}
        object.__setattr__(self, "homes", MappingProxyType(homes))
        object.__setattr__(self, "link_frames", MappingProxyType(dict(self.link_frames)))
        object.__setattr__(self, "mesh_paths", MappingProxyType(dict(self.mesh_paths)))
        object.__setattr__(self, "allowed_collisions", tuple(self.allowed_collisions))
        mask = self_check_mask(self.capsules.frame, self.capsule_links, self.allowed_collisions)
        object.__setattr__(self, "self_check", mask)

    # ---- construction -------------------------------------------------------------------------

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        base_link: str | None = None,
        tip_link: str | None = None,
        *,
        srdf: str | Path | None = None,
        package_dirs: Sequence[str | Path] | str | Path | None = None,
    ) -> Robot:
        """Load the chain from ``base_link`` to ``tip_link`` of a URDF file.

        Collision meshes become tight covers of capsules (:mod:`vofabrik.robot.mesh_cover`),
        their files found as ROS tools find them: ``package://NAME/rest`` in ``package_dirs``,
        then in the folders of ``ROS_PACKAGE_PATH``, each holding package ``NAME`` as a
        sub-folder (or being it), then the URDF's own folder (as PyBullet reads its files); a
        relative path from the URDF's folder. A chain without meshes is kept in a cache keyed
        by the file's text (:mod:`vofabrik.robot.urdf_cache`; ``VOFABRIK_CACHE_DIR=off`` turns
        it off), so a later process reads it back without importing the URDF parser; the mesh
        covers are cached by each mesh file's hash.

        Allowed collisions: an SRDF's ``<disable_collisions>`` when ``srdf`` is given; without
        one, the link pairs in contact at every configuration of a seeded sample (reported by
        an :class:`vofabrik.errors.AllowedCollisionWarning`). Pairs on the same or adjacent
        frames are never checked.

        Args:
            path: URDF file.
            base_link: Root of the chain; default the URDF's root link.
            tip_link: End of the chain; default the URDF's only leaf link.
            srdf: SRDF file (MoveIt's semantic description) whose ``<disable_collisions>`` pairs
                are not checked.
            package_dirs: Folders to find ``package://`` files in (Pinocchio's argument).

        Raises:
            UrdfError: The file is malformed, a link is missing, the links form no tree, the
                chain holds a joint type other than revolute, continuous or fixed, or a mesh
                file is missing (the message names the link and the path).
            SrdfError: The SRDF cannot be read or names a link the URDF does not have.
        """
        from vofabrik.robot.urdf_cache import parse_chain

        kwargs = parse_chain(
            Path(path), base_link=base_link, tip_link=tip_link, package_dirs=package_dirs
        )
        return cls._with_allowed(kwargs, srdf)

    @classmethod
    def from_urdf_string(
        cls,
        text: str,
        base_link: str | None = None,
        tip_link: str | None = None,
        *,
        srdf: str | Path | None = None,
        package_dirs: Sequence[str | Path] | str | Path | None = None,
    ) -> Robot:
        """Like :meth:`from_urdf`, from the URDF's XML text (relative mesh paths from the
        current folder)."""
        from vofabrik.robot.urdf_cache import parse_chain

        kwargs = parse_chain(
            text, base_link=base_link, tip_link=tip_link, package_dirs=package_dirs
        )
        return cls._with_allowed(kwargs, srdf)

    @classmethod
    def _with_allowed(cls, kwargs: dict, srdf: str | Path | None) -> Robot:
        """The robot of ``parse_chain``'s ``kwargs`` with the SRDF's allowed pairs, or the
        sampled ones (reported) without an SRDF."""
        kwargs = dict(kwargs)
        sampled = tuple(kwargs.pop("always_in_contact", ()))
        names = kwargs.pop("all_links", ())
        if srdf is not None:
            from vofabrik.robot.srdf import read_srdf

            return cls(**kwargs, allowed_collisions=read_srdf(Path(srdf), names))
        if sampled:
            from vofabrik.robot.contact_sample import report

            report(kwargs["name"], sampled)
        return cls(**kwargs, allowed_collisions=sampled)

    # ---- sizes and names ----------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        """Number of actuated joints ``n``."""
        return len(self.joint_names)

    @property
    def base_link(self) -> str:
        return self.link_names[0]

    @property
    def tip_link(self) -> str:
        return self.link_names[-1]

    @property
    def capsule_links(self) -> tuple[str, ...]:
        """The link of each capsule (``m`` names; a capsule of unknown link counts as its
        frame's link)."""
        if self.capsules.link:
            return self.capsules.link
        return tuple(self.link_names[int(f)] for f in self.capsules.frame)

    @property
    def self_pairs(self) -> np.ndarray:
        """The capsule pairs checked for self-collision, rows ``(i, k)`` with ``i < k`` in
        row-major order, ``(p, 2)`` int64 (the true entries of :attr:`self_check`)."""
        return checked_pairs(self.self_check)

    def joint_index(self, name: str) -> int:
        """Index of joint ``name``; raises :class:`UnknownNameError` listing the joints."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise UnknownNameError("joint", name, self.joint_names) from None

    @property
    def link_lengths(self) -> np.ndarray:
        """Distances between consecutive joint origins, then last joint to tip [m], ``(n,)``."""
        p = self.forward_kinematics(np.zeros(self.n_joints))
        return np.linalg.norm(np.diff(p, axis=0), axis=1)

    @property
    def reach(self) -> float:
        """Upper bound on the tip's distance from the first joint's origin [m]."""
        return float(self.link_lengths.sum())

    # ---- configurations -----------------------------------------------------------------------

    def home(self, name: str) -> np.ndarray:
        """A named configuration (a fresh writable copy), shape ``(n,)`` [rad]."""
        if name not in self.homes:
            raise UnknownNameError("pose", name, tuple(self.homes))
        return np.array(self.homes[name])

    def validate_q(self, q: object, field: str = "q", *, check_limits: bool = True) -> np.ndarray:
        """Return ``q`` as a float64 array of shape ``(n,)``, or raise naming what is wrong.

        Raises:
            InvalidInputError: wrong shape, NaN or infinite entries.
            JointLimitError: an entry outside its limits (when ``check_limits``).
        """
        try:
            arr = np.asarray(q, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidInputError(field, q, "not an array of numbers") from None
        if arr.shape != (self.n_joints,):
            raise InvalidInputError(field, q, f"expected shape ({self.n_joints},), got {arr.shape}")
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            j = int(bad[0])
            raise InvalidInputError(
                f"{field}[{self.joint_names[j]}]", float(arr[j]), "must be finite"
            )
        if check_limits:
            out = np.flatnonzero((arr < self.lower) | (arr > self.upper))
            if out.size:
                j = int(out[0])
                raise JointLimitError(
                    field,
                    self.joint_names[j],
                    float(arr[j]),
                    float(self.lower[j]),
                    float(self.upper[j]),
                )
        return np.ascontiguousarray(arr)

    def within_limits(self, q: np.ndarray) -> bool:
        """True when every entry of ``q`` lies inside its limits (exact comparison)."""
        q = np.asarray(q, dtype=np.float64)
        return bool(np.all((q >= self.lower) & (q <= self.upper)))

    # ---- kinematics ---------------------------------------------------------------------------

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """Joint origins then the tip, in the base link's frame [m].

        Args:
            q: Configuration ``(n,)``, or a batch ``(m, n)`` [rad].

        Returns:
            ``(n + 1, 3)``, or ``(m, n + 1, 3)`` for a batch.
        """
        try:
            qa = np.ascontiguousarray(q, dtype=np.float64)
        except (TypeError, ValueError):
            raise InvalidInputError("q", q, "not an array of numbers") from None
        if qa.ndim == 2:
            if qa.shape[1] != self.n_joints:
                raise InvalidInputError(
                    "q", q, f"expected shape (m, {self.n_joints}), got {qa.shape}"
                )
            if not np.all(np.isfinite(qa)):
                raise InvalidInputError("q", q, "must be finite")
            return kinematics.points_batch(self.origins, self.axes, qa)
        return kinematics.points(self.origins, self.axes, self.validate_q(qa, check_limits=False))

    def frames(self, q: np.ndarray) -> np.ndarray:
        """Homogeneous link frames in the base frame, ``(n + 2, 4, 4)``: base, links, tip."""
        q = self.validate_q(q, check_limits=False)
        return kinematics.frames(self.origins, self.axes, q)

    def tip(self, q: np.ndarray) -> np.ndarray:
        """Tip position in the base frame [m], shape ``(3,)``."""
        return self.forward_kinematics(q)[-1]

    def capsules_world(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Link capsules in the base frame: ends ``a`` and ``b`` ``(m, 3)`` [m], radii ``(m,)``."""
        f = self.frames(q)
        c = self.capsules
        a = kinematics.transform_points(f, c.frame, c.a)
        b = kinematics.transform_points(f, c.frame, c.b)
        return a, b, np.array(c.radius)

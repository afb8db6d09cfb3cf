"""Exceptions raised for bad input.

Every error that vofabrik raises derives from :class:`VofabrikError`; each concrete error also
derives from the builtin that fits it (``ValueError``, ``KeyError`` ...): catch either.
Algorithmic outcomes (not converged, unreachable, blocked) are never exceptions: they are statuses
in the result records.
"""

from __future__ import annotations


class VofabrikError(Exception):
    """Root of every exception raised by vofabrik."""


class UrdfError(VofabrikError, ValueError):
    """A URDF file or string that cannot be turned into a serial chain.

    Attributes:
        source: The file path (or ``"<string>"``) that was read.
        element: The URDF element at fault (a joint or link name), or ``None``.
    """

    def __init__(self, message: str, *, source: str = "<string>", element: str | None = None):
        super().__init__(f"{source}: {message}")
        self.source = source
        self.element = element


class UnsupportedJointError(UrdfError):
    """A joint in the chain is neither revolute, continuous nor fixed.

    Attributes:
        joint_type: The URDF type of the joint, e.g. ``"prismatic"``.
    """

    def __init__(self, joint: str, joint_type: str, *, source: str = "<string>"):
        super().__init__(
            f"joint {joint!r} has type {joint_type!r}; vofabrik supports revolute, continuous "
            "and fixed joints only",
            source=source,
            element=joint,
        )
        self.joint_type = joint_type


class InvalidInputError(VofabrikError, ValueError):
    """A malformed numeric input: wrong shape, NaN or infinite, negative where it must not be.

    Attributes:
        field: Name of the offending argument or file field.
        value: The offending value.
    """

    def __init__(self, field: str, value: object, reason: str):
        super().__init__(f"{field}={value!r}: {reason}")
        self.field = field
        self.value = value


class FileFieldError(InvalidInputError):
    """A file (or frame) with a bad field; the message names the source and the field.

    Attributes:
        source: The file path (or frame label) that was read.
        field: The offending field. value: Its value. reason: What is wrong with it.
    """

    def __init__(self, source: str, field: str, value: object, reason: str):
        VofabrikError.__init__(self, f"{source}: {field}: {reason} (got {value!r})")
        self.source = source
        self.field = field
        self.value = value
        self.reason = reason


class JointLimitError(VofabrikError, ValueError):
    """A configuration with a joint outside its limits.

    Attributes:
        joint: Joint name.
        value: Its angle in [rad].
        lower: Lower limit in [rad].
        upper: Upper limit in [rad].
    """

    def __init__(self, field: str, joint: str, value: float, lower: float, upper: float):
        super().__init__(
            f"{field}: joint {joint!r} = {value!r} rad is outside its limits "
            f"[{lower!r}, {upper!r}] rad"
        )
        self.field = field
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper


class UnknownNameError(VofabrikError, KeyError):
    """A joint, link, robot or pose name that does not exist; the message lists the valid names.

    Attributes:
        kind: What was looked up (``"joint"``, ``"link"``, ``"pose"`` ...).
        name: The name asked for.
        choices: The valid names.
    """

    def __init__(self, kind: str, name: str, choices: tuple[str, ...] | list[str]):
        shown = ", ".join(repr(c) for c in choices[:30])
        more = "" if len(choices) <= 30 else f", ... ({len(choices)} in all)"
        super().__init__(f"unknown {kind} {name!r}; valid: {shown}{more}")
        self.kind = kind
        self.name = name
        self.choices = tuple(choices)

    def __str__(self) -> str:  # KeyError would quote the message again
        return str(self.args[0])


class SrdfError(VofabrikError, ValueError):
    """An SRDF file that cannot be used; the message names the file and the element.

    Attributes:
        source: The file path that was read.
        element: The element or link name at fault, or ``None``.
    """

    def __init__(self, message: str, *, source: str, element: str | None = None):
        super().__init__(f"{source}: {message}")
        self.source = source
        self.element = element


class MissingExtraError(VofabrikError):
    """An optional extra (``viz``, ``sweep``'s Parquet or Ray) is needed but not installed;
    ``module`` is the missing module ("" when not known)."""

    def __init__(self, message: str, module: str = "") -> None:
        self.module = module
        super().__init__(message)


class AllowedCollisionWarning(UserWarning):
    """Link pairs were found in contact at every sampled configuration and are not checked
    (a robot loaded without an SRDF); the message lists them."""

"""Mesh file names of a URDF to files, as ROS tools resolve them.

* ``package://NAME/rest``: ``DIR/NAME/rest`` for each ``DIR`` of ``package_dirs`` (Pinocchio's
  argument), then of ``ROS_PACKAGE_PATH`` (``:``-separated), or ``DIR/rest`` where ``DIR``
  itself is the package folder ``NAME``; last the URDF's own folder, ``URDF_DIR/NAME/rest`` and
  ``URDF_DIR/rest`` (how PyBullet reads the descriptions it ships).
* ``file:///abs/path``, an absolute path: that file.
* A relative path: from the URDF's folder (from the current folder for a URDF given as text).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from vofabrik.errors import UrdfError

#: The environment variable ROS 1 tools read package folders from.
ROS_ENV = "ROS_PACKAGE_PATH"


def package_dirs_of(value: Sequence[str | Path] | str | Path | None) -> tuple[Path, ...]:
    """``package_dirs`` as a tuple of paths (one path or many; None: none)."""
    if value is None:
        return ()
    if isinstance(value, (str, Path)):
        return (Path(value),)
    return tuple(Path(v) for v in value)


def ros_package_path() -> tuple[Path, ...]:
    """The folders of ``ROS_PACKAGE_PATH`` (empty entries dropped)."""
    return tuple(Path(p) for p in os.environ.get(ROS_ENV, "").split(os.pathsep) if p)


def candidates(name: str, urdf_dir: Path | None, package_dirs: tuple[Path, ...]) -> list[Path]:
    """Every file ``name`` may stand for, in the order they are tried."""
    if name.startswith("package://"):
        rest = name[len("package://") :]
        package, _, inner = rest.partition("/")
        out: list[Path] = []
        for d in (*package_dirs, *ros_package_path()):
            out.append(d / package / inner)
            if d.name == package:
                out.append(d / inner)
        if urdf_dir is not None:
            out += [urdf_dir / package / inner, urdf_dir / inner]
        return out
    if name.startswith("file://"):
        return [Path(name[len("file://") :])]
    p = Path(name)
    if p.is_absolute():
        return [p]
    return [(urdf_dir or Path.cwd()) / p]


def resolve(
    name: str,
    link: str,
    urdf_dir: Path | None,
    package_dirs: tuple[Path, ...],
    source: str,
) -> Path:
    """The file of mesh ``name`` of ``link``'s collision shape (absolute).

    Raises:
        UrdfError: No candidate file exists; the message names the link, the mesh and every
            path tried.
    """
    tried = candidates(name, urdf_dir, package_dirs)
    for p in tried:
        if p.is_file():
            return p.resolve()
    hint = ""
    if name.startswith("package://"):
        hint = f"; pass package_dirs= (or set {ROS_ENV}) to the folder that holds the package"
    raise UrdfError(
        f"collision mesh {name!r} of link {link!r} not found (looked in "
        f"{[str(p) for p in tried]}){hint}",
        source=source,
        element=link,
    )

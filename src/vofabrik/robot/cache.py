"""The cache folder of parsed URDF chains and mesh covers."""

from __future__ import annotations

import os
from pathlib import Path

#: The environment variable that moves the cache (``off`` or empty: no cache).
ENV = "VOFABRIK_CACHE_DIR"


def cache_dir() -> Path | None:
    """The cache folder, or None when the cache is off."""
    env = os.environ.get(ENV)
    if env is not None:
        return None if env.strip() in ("", "off") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "vofabrik" / "urdf"

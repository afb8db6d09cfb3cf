"""Clear numba's cached kernels of vofabrik when any of its sources changed.

numba (``cache=True``) keys each function's cache by the time stamp and size of that function's
own file, but a kernel's compiled code includes the kernels it calls from other modules. After an
in-place update (``git pull`` in an editable install, an edit during development) a kernel whose
file did not change would run, from its cache, the old version of a callee that did change: a
crash when the callee's work arrays changed shape, or old results.

:func:`guard` (run when this module is imported, which ``import vofabrik`` does first, before
any kernel runs) fingerprints the package's
sources (each ``.py`` file's relative path, size and modification time) and, when the
fingerprint differs from the one stored beside the caches, deletes every ``*.nbi``/``*.nbc`` file
of the package, so each kernel is compiled afresh once. It does nothing when the package folder
cannot be written (numba then cannot cache there either) or when ``NUMBA_CACHE_DIR`` moves the
caches elsewhere.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: The package's folder (this module lives in its ``_jit`` subpackage).
PACKAGE = Path(__file__).resolve().parent.parent
STAMP = PACKAGE / "__pycache__" / "numba-sources.stamp"


def fingerprint(root: Path = PACKAGE) -> str:
    """A hash of the relative path, size and modification time of every ``.py`` under ``root``."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        st = path.stat()
        h.update(f"{path.relative_to(root).as_posix()}\0{st.st_size}\0{st.st_mtime_ns}\n".encode())
    return h.hexdigest()


def clear(root: Path = PACKAGE) -> int:
    """Delete the numba cache files under ``root``; returns how many."""
    n = 0
    for pattern in ("*.nbi", "*.nbc"):
        for f in root.rglob(f"__pycache__/{pattern}"):
            try:
                f.unlink()
                n += 1
            except FileNotFoundError:
                pass
    return n


def guard(root: Path = PACKAGE, stamp: Path | None = None) -> bool:
    """Clear the caches if the sources changed since the last call; returns whether it did."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False
    stamp = stamp if stamp is not None else root / "__pycache__" / STAMP.name
    try:
        now = fingerprint(root)
        if stamp.exists() and stamp.read_text(encoding="utf-8") == now:
            return False
        if not os.access(root, os.W_OK):
            return False
        clear(root)
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(now, encoding="utf-8")
        os.replace(tmp, stamp)
        return True
    except OSError:
        return False


guard()

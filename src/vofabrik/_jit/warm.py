"""Compile VO-FABRIK's kernels in a second process while the first plan runs.

From an empty numba cache most of a first run is compilation, and one process compiles one
kernel at a time. The default planner's first steps need the differential-IK, motion-check and
tip-VO kernels; VO-FABRIK's step kernels (the largest to compile) are needed later, or only by
the experiment's comparison run. :func:`start` runs a short VO-FABRIK plan in a child process,
which writes those kernels to the shared cache, so that the parent loads them instead of
compiling them. It does nothing when the cache already holds them; the child changes no
result (it only fills the cache) and the parent never waits for it.

``python3 -m vofabrik._jit.warm`` runs the child's workload in the foreground.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

#: Set in the child's environment, so that it never starts a child of its own.
CHILD = "VOFABRIK_WARM_CHILD"


def needed() -> bool:
    """Whether numba's cache lacks VO-FABRIK's step kernel (a fresh install or a changed
    source: :mod:`vofabrik._jit.numba_cache` cleared it)."""
    from vofabrik._jit.jit import is_cached
    from vofabrik.planning import fast_step

    return not is_cached(fast_step.first_velocity_step)


def start() -> subprocess.Popen | None:
    """Start the child (see the module's docstring), or None when it is not needed, when this
    process is such a child, or when the platform cannot start it."""
    if os.environ.get(CHILD) or not needed():
        return None
    env = dict(os.environ, **{CHILD: "1"})
    try:
        return subprocess.Popen(
            [sys.executable, "-m", __name__],
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    except OSError:
        return None


def stop(child: subprocess.Popen | None) -> None:
    """End ``child`` if it still runs (what it wrote to the cache stays valid)."""
    if child is not None and child.poll() is None:
        child.terminate()
        try:
            child.wait(timeout=5)
        except subprocess.TimeoutExpired:
            child.kill()


def workload() -> None:
    """A few VO-FABRIK steps from both built-in homes: they reach the step's kernels."""
    from vofabrik.planning.planner import plan
    from vofabrik.scene.builtin import cavity

    for home in ("extended", "wrapped"):
        scene = cavity(home)
        plan(replace(scene, goals=scene.goals[:1], max_steps=3), solver="vo-fabrik")


if __name__ == "__main__":
    workload()

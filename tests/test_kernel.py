"""The kernels compiled without numba's reference counts (:mod:`vofabrik.kernel`)."""

from __future__ import annotations

import hashlib
import importlib
import os
import pkgutil
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from numba.core import types
from numba.core.registry import CPUDispatcher

import vofabrik
from vofabrik import kernel

#: A short run that goes through the compiled step, the Python path's later IK tries (the
#: wrapped start's first steps try two or three variants) and the motion check.
PLAN = """
import hashlib
from dataclasses import replace
import vofabrik
from vofabrik import kernel
sc = vofabrik.load_scene("cavity-wrapped")
tr = vofabrik.plan(replace(sc, goals=sc.goals[:1], max_steps=20))
print(kernel.UNCOUNTED, hashlib.sha256(tr.positions.tobytes()).hexdigest())
"""


def _short_run() -> vofabrik.Trajectory:
    sc = vofabrik.load_scene("cavity-wrapped")
    return vofabrik.plan(replace(sc, goals=sc.goals[:1], max_steps=20))


def _kernels() -> list[tuple[str, CPUDispatcher]]:
    """Every dispatcher in the package compiled without reference counts."""
    found = []
    for info in pkgutil.walk_packages(vofabrik.__path__, "vofabrik."):
        if ".viz" in info.name or ".sweep" in info.name:
            continue  # optional extras, no kernels
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if (
                isinstance(obj, CPUDispatcher)
                and obj.py_func.__module__ == mod.__name__
                and obj.targetoptions.get("_nrt") is False
            ):
                found.append((f"{mod.__name__}.{name}", obj))
    return found


def _has_array(ty: types.Type) -> bool:
    if isinstance(ty, types.Array):
        return True
    if isinstance(ty, types.BaseTuple):
        return any(_has_array(t) for t in ty.types)
    return False


@pytest.mark.skipif(not kernel.UNCOUNTED, reason="this numba compiles every kernel counted")
def test_no_kernel_returns_an_array() -> None:
    _short_run()  # compiles (or loads) the planner's kernels
    scene = vofabrik.load_scene("cavity-extended")
    vofabrik.solve_ik_batch(scene.robot, np.array([[2.2, 0.0, 0.0], [2.3, 0.1, 0.0]]), scene=scene)
    kernels = _kernels()
    compiled = [(name, d) for name, d in kernels if d.overloads]
    assert {"vofabrik.vo._forward_pass", "vofabrik.vo._iterate"} <= {n for n, _ in compiled}
    for name, d in compiled:
        for sig, cres in d.overloads.items():
            assert not _has_array(cres.signature.return_type), (name, sig)


@pytest.mark.skipif(not kernel.UNCOUNTED, reason="this numba compiles every kernel counted")
def test_counted_and_uncounted_kernels_plan_the_same(tmp_path) -> None:
    """The same run planned with every kernel compiled the usual way (reference counts on, in a
    process of its own with its own numba cache) gives the same positions bit for bit."""
    env = dict(os.environ, VOFABRIK_COUNTED="1", NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    out = subprocess.run(
        [sys.executable, "-c", PLAN], env=env, capture_output=True, text=True, check=True
    )
    counted, digest = out.stdout.split()
    assert counted == "False"  # the child did compile with the counts
    here = hashlib.sha256(_short_run().positions.tobytes()).hexdigest()
    assert digest == here

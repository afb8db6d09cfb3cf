"""The kernels compiled without numba's reference counts (:mod:`vofabrik._jit.kernel`)."""

from __future__ import annotations

import dis
import hashlib
import importlib
import os
import pkgutil
import subprocess
import sys
import types as pytypes
from dataclasses import replace

import numpy as np
import pytest
from numba.core import types
from numba.core.registry import CPUDispatcher

import vofabrik
from vofabrik._jit import kernel

#: A short run that goes through the compiled step, the Python path's later IK tries (the
#: wrapped start's first steps try two or three variants) and the motion check.
PLAN = """
import hashlib
from dataclasses import replace
import vofabrik
from vofabrik._jit import kernel
sc = vofabrik.load_scene("cavity-wrapped")
tr = vofabrik.plan(replace(sc, goals=sc.goals[:1], max_steps=20), solver="vo-fabrik")
print(kernel.UNCOUNTED, hashlib.sha256(tr.positions.tobytes()).hexdigest())
"""


#: Plans the short run and the extended cavity run twice and prints how many of numba's
#: allocations the second time left unfreed (the trajectories deleted, garbage collected).
LEAKS = """
import gc
from dataclasses import replace
from numba.core.runtime import rtsys
import vofabrik
sc = vofabrik.load_scene("cavity-wrapped")
runs = (replace(sc, goals=sc.goals[:1], max_steps=20), vofabrik.load_scene("cavity-extended"))
def plan_all():
    for scene in runs:
        for solver in ("vo-fabrik", "auto"):
            tr = vofabrik.plan(scene, solver=solver)
            del tr
    gc.collect()
plan_all()
s0 = rtsys.get_allocation_stats()
plan_all()
s1 = rtsys.get_allocation_stats()
print(s1.alloc - s0.alloc, (s1.alloc - s0.alloc) - (s1.free - s0.free))
"""


def _short_run() -> vofabrik.Trajectory:
    sc = vofabrik.load_scene("cavity-wrapped")
    return vofabrik.plan(replace(sc, goals=sc.goals[:1], max_steps=20), solver="vo-fabrik")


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


def _load_cached(d: CPUDispatcher) -> None:
    """Load into ``d`` each of its compilations that numba's cache holds for this machine.

    A kernel that only other kernels call has none in a process whose callers came from the
    cache (their code holds its code), so without this the test below saw the kernels only
    when the run compiled them, in a fresh cache: it failed on every later run."""
    try:
        index = d._cache._cache_file._load_index()
        magic = d.targetctx.codegen().magic_tuple()
    except AttributeError:  # no cache for this function
        return
    for sig, key_magic, _ in index:
        if key_magic == magic and tuple(sig) not in d.overloads:
            d.compile(tuple(sig))  # from the cache: the index holds it


@pytest.mark.skipif(not kernel.UNCOUNTED, reason="this numba compiles every kernel counted")
def test_no_kernel_returns_an_array() -> None:
    _short_run()  # compiles (or loads) the planner's kernels
    scene = vofabrik.load_scene("cavity-extended")
    vofabrik.solve_ik_batch(scene.robot, np.array([[2.2, 0.0, 0.0], [2.3, 0.1, 0.0]]), scene=scene)
    kernels = _kernels()
    for _, d in kernels:
        _load_cached(d)
    compiled = [(name, d) for name, d in kernels if d.overloads]
    assert {"vofabrik.ik.vo._forward_pass", "vofabrik.ik.vo._iterate"} <= {n for n, _ in compiled}
    for name, d in compiled:
        for sig, cres in d.overloads.items():
            assert not _has_array(cres.signature.return_type), (name, sig)


def _callees(d: CPUDispatcher) -> list[CPUDispatcher]:
    """The compiled functions a dispatcher's Python source calls (by name or ``module.name``)."""
    g = d.py_func.__globals__
    out = []
    codes = [d.py_func.__code__]
    while codes:
        co = codes.pop()
        codes += [c for c in co.co_consts if isinstance(c, pytypes.CodeType)]
        prev: object = None
        for ins in dis.get_instructions(co):
            val = None
            if ins.opname == "LOAD_GLOBAL":
                val = g.get(ins.argval)
            elif ins.opname in ("LOAD_ATTR", "LOAD_METHOD"):
                if isinstance(prev, pytypes.ModuleType):
                    val = getattr(prev, ins.argval, None)
            if isinstance(val, CPUDispatcher):
                out.append(val)
            prev = val
    return out


def test_kernels_call_only_kernels_and_inlined_functions() -> None:
    """A kernel runs without reference counts, so an array that a counted function returns to
    it is never freed (the motion check's capsule bounds and the warm start's frames leaked so,
    two allocations a motion check, until 2026-12-20): a kernel calls only other kernels and
    functions inlined into it (compiled under its rules: an allocation there fails to
    compile)."""
    kernels = _kernels()
    assert len(kernels) >= 20
    seen = 0
    for name, d in kernels:
        for c in _callees(d):
            seen += 1
            uncounted = c.targetoptions.get("_nrt") is False
            inlined = c.targetoptions.get("inline") == "always"
            assert uncounted or inlined, (name, c.py_func.__qualname__)
    assert seen >= 30


def test_planning_leaks_no_numba_allocation() -> None:
    """Planning twice more, with every trajectory freed, leaves none of numba's allocations
    behind (a child process with numba's allocation counts on)."""
    env = dict(os.environ, NUMBA_NRT_STATS="1")
    out = subprocess.run(
        [sys.executable, "-c", LEAKS], env=env, capture_output=True, text=True, check=True
    )
    allocations, unfreed = (int(x) for x in out.stdout.split())
    assert allocations > 1000  # the runs did allocate through numba
    assert unfreed == 0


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

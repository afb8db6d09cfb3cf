"""The decorator of the hot kernels that allocate nothing: numba's ``njit`` without ref counts.

numba keeps every array alive by an atomic reference count: each view it makes (``F[j]``,
``obs_c[i]``, an array bound to a parameter of an inlined function) costs a locked increment and
a locked decrement wherever its pruning pass cannot pair them up, which in loops with branches it
mostly cannot. On this project's planner, and most of all in the IK's FABRIK passes
(:func:`vofabrik.ik.vo.vo_solve`), these locked operations are a large share of the time (see
``docs/benchmarks.md``).

:func:`kernel` compiles a function with numba's ``_nrt=False`` option, under which no reference is
counted. Such a function must not allocate (``np.empty``, ``.copy()``, array arithmetic, a slice
assignment numba may route through a temporary, returning an array): numba refuses that when it
compiles it ("NRT required but not enabled"), so that rule is checked, not trusted. It takes
its work arrays from its caller, which holds them for the call, so no array it sees can be freed
under it. It must not return an array, not even one it was given: its caller would count a
reference that was never taken, and free the array under its owner (a corrupted heap). Nor
may it call a counted function that returns an array: the kernel never frees it (a leak per
call); it calls only kernels and
``inline="always"`` functions. ``tests/test_kernel.py`` checks every compiled kernel's return
type and its callees, and that planning leaves no numba allocation unfreed. Its results are the
same bit for bit (the same arithmetic; only the counting goes).

When an installed numba no longer knows the (private) option, or the environment sets
``VOFABRIK_COUNTED=1`` (to rule this out when hunting a memory fault; give it its own
``NUMBA_CACHE_DIR``, since numba's cache may not tell the two builds apart), :func:`kernel` is
plain ``njit(cache=True)``: slower, the same results (``tests/test_kernel.py`` compares them).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba import njit
from numba.core import cpu

F = TypeVar("F", bound=Callable[..., Any])

#: Whether :func:`kernel` compiles without reference counting (numba knows how, and
#: ``VOFABRIK_COUNTED`` does not ask otherwise).
UNCOUNTED = hasattr(cpu.CPUTargetOptions, "_nrt") and os.environ.get("VOFABRIK_COUNTED") != "1"


def kernel(fn: F) -> F:
    """``njit(cache=True)`` without numba's reference counting (see the module's docstring).

    (An ``inline="always"`` function needs no such decorator: it is compiled into its caller,
    with the caller's options. Small helpers called once per joint or per pair are better so: a
    call passes every array argument by value, several machine words apiece, which in the IK's
    forward pass costs more than the helpers' arithmetic.)
    """
    options: dict[str, Any] = {"cache": True}
    if UNCOUNTED:
        options["_nrt"] = False
    compiled: Any = njit(**options)(fn)
    return cast(F, compiled)

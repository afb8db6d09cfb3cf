"""vofabrik._jit.jit: the clock without numba's compiler, the records, the progress line."""

from __future__ import annotations

import io
import sys
import time

import numpy as np
from numba import njit

import vofabrik
from vofabrik._jit import jit
from vofabrik.ik import vo, vo_intervals
from vofabrik.scene import Scene


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _fresh_kernels():
    """Two kernels no cache holds (``cache`` off), ``outer`` calling ``inner``."""

    @njit
    def inner(x):
        return x * 2.0 + 1.0

    @njit
    def outer(x):
        return inner(x) - 1.0

    return inner, outer


def test_compiling_is_recorded_and_kept_out_of_the_clock():
    _, outer = _fresh_kernels()
    s0, c0, w0 = jit.seconds(), jit.clock(), time.perf_counter()
    assert outer(1.5) == 3.0  # compiles outer, and inner inside it
    s1, c1, w1 = jit.seconds(), jit.clock(), time.perf_counter()
    mine = [r for r in jit.records() if r.name.endswith("_fresh_kernels.<locals>.outer")]
    (rec,) = mine[-1:]
    nested = [r for r in jit.records() if r.name.endswith("_fresh_kernels.<locals>.inner")][-1]
    assert rec.depth == 0 and nested.depth == 1 and rec.own < rec.seconds
    # the compiler's time covers the compilation, and the clock leaves it out
    assert s1 - s0 >= rec.seconds > 0
    assert (c1 - c0) <= (w1 - w0) - (s1 - s0) + 1e-3
    s2 = jit.seconds()
    outer(2.0)  # compiled now: no time in the compiler
    assert jit.seconds() == s2


def test_callees_follow_calls_through_modules_and_skip_inlined_functions():
    got = jit.callees(vo.vo_solve)
    assert vo._iterate in got and vo._forward_pass in got
    assert vo_intervals.rot not in got  # inline="always": compiled into its callers
    assert vo.vo_solve not in got


def test_the_progress_line_counts_what_compiles(monkeypatch):
    monkeypatch.setattr(jit, "PACKAGE", __name__ + ".")  # count this module's kernels
    _, outer = _fresh_kernels()
    term = _Terminal()
    with jit.progress(term):
        outer(1.0)
    text = term.getvalue()
    assert "compiling kernels (first run only) ... 0/2" in text
    assert "compiling kernels (first run only) ... 2/2" in text
    assert "compiled 2 kernels in" in text and text.endswith("(cached for the next runs)\n")
    assert "\n" not in text[:-1]  # one line, rewritten in place


def test_no_line_when_the_stream_is_not_a_terminal(monkeypatch):
    monkeypatch.setattr(jit, "PACKAGE", __name__ + ".")
    _, outer = _fresh_kernels()
    log = io.StringIO()
    with jit.progress(log):
        outer(1.0)
    assert log.getvalue() == ""


def test_other_output_starts_on_a_line_of_its_own(monkeypatch, capsys):
    monkeypatch.setattr(jit, "PACKAGE", __name__ + ".")
    monkeypatch.setattr(jit, "_isatty", lambda stream: True)
    inner, outer = _fresh_kernels()
    with jit.progress():
        inner(1.0)
        print("a message", flush=True)
        print("on stderr", file=sys.stderr)
        outer(1.0)
    out, err = capsys.readouterr()
    assert out == "a message\n"
    lines = err.split("\n")
    assert lines[0].endswith("1/1") and lines[0].startswith("\rcompiling kernels")
    assert lines[1] == "on stderr"
    assert "... 2/2\rcompiled 2 kernels in" in lines[2] and lines[3] == ""


def test_step_times_come_from_the_clock_without_compilation(monkeypatch):
    """The planner times its steps with ``jit.clock``: with a clock that advances by one
    second a call, every step takes one second."""
    ticks = iter(range(10**6))
    monkeypatch.setattr(jit, "clock", lambda: float(next(ticks)))
    arm = vofabrik.robots.snake(5, link_length=0.13)
    traj = vofabrik.plan(Scene(arm, np.zeros(5), [[0.5, 0.25, 0.1]], max_steps=5))
    assert len(traj.steps) == 5 and jit is jit
    assert all(s.compute_time == 1.0 for s in traj.steps)

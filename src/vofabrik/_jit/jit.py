"""What numba compiles and how long it takes: a clock without it, and a progress line.

numba compiles a kernel the first time it is called with new argument types, unless its cache
holds it (``cache=True``; see :mod:`vofabrik._jit.numba_cache`); the first run of a fresh install
compiles every kernel it reaches, about a minute's work. This module listens to numba's events
(:mod:`numba.core.event`) from its import on:

* :func:`clock` is ``time.perf_counter()`` less the time spent in numba's compiler (compiling
  a kernel or loading it from the cache), so timings taken with it (the planner's step times)
  never include compilation; :func:`seconds` is that compiler time so far.
* :func:`records` lists every kernel compiled in this process, with its time.
* :func:`progress` shows one line on a terminal while vofabrik's kernels compile:
  ``compiling kernels (first run only) ... 12/40``. The total counts the kernels that the
  kernel being compiled calls, directly or through others, and that neither this process nor
  the cache holds yet; it grows when a kernel that is not among them starts compiling.
"""

from __future__ import annotations

import sys
import threading
import time
import types
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO, cast

from numba.core import event
from numba.core.registry import CPUDispatcher

PACKAGE = __name__.split(".")[0] + "."


@dataclass(frozen=True)
class Compiled:
    """One compilation of a kernel.

    Attributes:
        name: ``module.qualname`` of the Python function.
        signature: The argument types, as numba writes them.
        seconds: Wall time of the compilation, the kernels it compiled on the way included [s].
        own: ``seconds`` less those kernels' compilations [s].
        depth: How many compilations it ran inside (0: called from Python).
    """

    name: str
    signature: str
    seconds: float
    own: float
    depth: int


def _name(dispatcher: Any) -> str:
    f = dispatcher.py_func
    return f"{f.__module__}.{f.__qualname__}"


def _ours(dispatcher: Any) -> bool:
    return _name(dispatcher).startswith(PACKAGE)


def _inlined(dispatcher: Any) -> bool:
    return dispatcher.targetoptions.get("inline", "never") == "always"


def is_cached(dispatcher: Any) -> bool:
    """Whether numba's cache has an index for ``dispatcher`` (it then loads, not compiles)."""
    try:
        return Path(dispatcher._cache._cache_file._index_path).exists()
    except AttributeError:  # no cache, or another numba's internals
        return False


def _names(code: types.CodeType) -> set[str]:
    out = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            out |= _names(const)
    return out


def callees(dispatcher: Any) -> set[Any]:
    """The vofabrik kernels that ``dispatcher``'s function calls, directly or through others
    (read from the names its code uses: globals, and attributes of modules it uses); inlined
    functions are compiled into their callers, so they are not listed, but what they call is."""
    seen: set[Any] = set()
    out: set[Any] = set()
    todo = [dispatcher]
    while todo:
        d = todo.pop()
        f = d.py_func
        names = _names(f.__code__)
        scope = dict(f.__globals__)
        for name, cell in zip(f.__code__.co_freevars, f.__closure__ or ()):
            try:
                scope[name] = cell.cell_contents
            except ValueError:  # an empty cell
                pass
        found = []
        for name in names:
            obj = scope.get(name)
            if isinstance(obj, types.ModuleType):
                found += [getattr(obj, n, None) for n in names]
            else:
                found.append(obj)
        for obj in found:
            if isinstance(obj, CPUDispatcher) and obj not in seen and _ours(obj):
                seen.add(obj)
                todo.append(obj)
                if not _inlined(obj):
                    out.add(obj)
    out.discard(dispatcher)
    return out


class _Watch(event.Listener):
    """Records numba's compilations (``numba:compile``) and the time in its compiler
    (``numba:compiler_lock``, held while a kernel compiles or loads from the cache)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.compiler_s = 0.0
        self.records: list[Compiled] = []
        self._held: dict[int, tuple[int, float]] = {}  # thread -> (depth, since)
        self._stack: list[list[Any]] = []  # [dispatcher, signature, start, nested seconds]
        self.line: _Line | None = None

    def on_start(self, ev: event.Event) -> None:
        if ev.kind == "numba:compiler_lock":
            tid = threading.get_ident()
            depth, since = self._held.get(tid, (0, 0.0))
            self._held[tid] = (depth + 1, time.perf_counter() if depth == 0 else since)
            return
        d = ev.data["dispatcher"]
        with self.lock:
            nested = bool(self._stack)
            self._stack.append([d, str(ev.data["args"]), time.perf_counter(), 0.0])
        if self.line is not None and _ours(d):
            self.line.starts(d, nested)

    def on_end(self, ev: event.Event) -> None:
        if ev.kind == "numba:compiler_lock":
            tid = threading.get_ident()
            depth, since = self._held.get(tid, (1, time.perf_counter()))
            if depth <= 1:
                self._held.pop(tid, None)
                with self.lock:
                    self.compiler_s += time.perf_counter() - since
            else:
                self._held[tid] = (depth - 1, since)
            return
        with self.lock:
            d, sig, start, nested = self._stack.pop()
            took = time.perf_counter() - start
            self.records.append(Compiled(_name(d), sig, took, took - nested, len(self._stack)))
            if self._stack:
                self._stack[-1][3] += took
        if self.line is not None and _ours(d):
            self.line.ends(d)


_WATCH = _Watch()
event.register("numba:compile", _WATCH)
event.register("numba:compiler_lock", _WATCH)


def seconds() -> float:
    """Wall seconds this process has spent in numba's compiler so far (compiling kernels or
    loading them from the cache), the running compilation included."""
    with _WATCH.lock:
        s = _WATCH.compiler_s
    depth, since = _WATCH._held.get(threading.get_ident(), (0, 0.0))
    return s + (time.perf_counter() - since if depth else 0.0)


def clock() -> float:
    """``time.perf_counter()`` less :func:`seconds` [s]: differences of it are the time spent
    outside numba's compiler."""
    return time.perf_counter() - seconds()


def records() -> tuple[Compiled, ...]:
    """Every compilation in this process so far, in the order they finished."""
    with _WATCH.lock:
        return tuple(_WATCH.records)


class _Line:
    """The progress line on ``stream``, rewritten in place; nothing when ``stream`` is not a
    terminal (a log or a pipe keeps the output it had, one line per error and so on).

    It counts the kernels that compiled while it was shown (``done``) against those expected
    (``expected``): each kernel that starts compiling from Python, or that was not expected,
    adds the kernels it calls that neither this process nor numba's cache holds."""

    LABEL = "compiling kernels (first run only) ..."

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.tty = _isatty(stream)
        self.open = False  # our line is the last one written, without its newline
        self.started = False  # whether a kernel of ours has started compiling
        self.width = 0
        self.expected: set[Any] = set()
        self.done: set[Any] = set()

    def starts(self, d: Any, nested: bool) -> None:
        self.started = True
        if not nested or d not in self.expected:
            self.expected |= {c for c in callees(d) if not c.overloads and not is_cached(c)}
        self.expected.add(d)
        self._show()

    def ends(self, d: Any) -> None:
        self.done.add(d)
        self._show()

    def _show(self) -> None:
        if self.tty:
            self._write(f"{self.LABEL} {len(self.done)}/{len(self.expected | self.done)}")

    def _write(self, text: str) -> None:
        pad = " " * max(0, self.width - len(text))
        self.width = len(text)
        self.stream.write(f"\r{text}{pad}")
        self.stream.flush()
        self.open = True

    def close(self) -> None:
        """End the line (before anything else is written to the stream)."""
        if self.open:
            self.stream.write("\n")
            self.stream.flush()
            self.open = False
            self.width = 0

    def finish(self, took: float) -> None:
        """The last state: how many kernels compiled, in ``took`` seconds of compiling."""
        if not self.started or not self.tty:
            return
        self._write(f"compiled {len(self.done)} kernels in {took:.0f} s (cached for the next runs)")
        self.close()


class _Stream:
    """``stream`` for the other writers while the progress line shows: each write ends the
    line first, so the line never runs into their text."""

    def __init__(self, stream: TextIO, line: _Line) -> None:
        self._stream = stream
        self._line = line

    def write(self, text: str) -> int:
        if text:
            self._line.close()
        return self._stream.write(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextmanager
def progress(stream: TextIO | None = None) -> Iterator[None]:
    """Show the compiling line on ``stream`` (default ``sys.stderr``) while the block runs.

    On a terminal, ``sys.stderr`` and (when it is a terminal too) ``sys.stdout`` are wrapped
    meanwhile so that other output starts on a line of its own."""
    out = stream if stream is not None else sys.stderr
    line = _Line(out)
    before = seconds()
    previous, _WATCH.line = _WATCH.line, line
    saved = (sys.stdout, sys.stderr)
    if line.tty:
        if stream is None or stream is sys.stderr:
            sys.stderr = cast(TextIO, _Stream(sys.stderr, line))
        if _isatty(sys.stdout):
            sys.stdout = cast(TextIO, _Stream(sys.stdout, line))
    try:
        yield
    finally:
        _WATCH.line = previous
        sys.stdout, sys.stderr = saved
        line.finish(seconds() - before)


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no such method, or a closed file
        return False

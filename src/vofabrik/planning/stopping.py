"""Stopping a planning run cleanly: Ctrl-C or a time limit ends it between two steps.

:func:`vofabrik.plan` returns what it planned so far, marked ``partial``, when a
``KeyboardInterrupt`` reaches it. Python raises that wherever the signal lands, so
:class:`StopBetweenSteps` instead records the first Ctrl-C (and watches a deadline) and raises the
interrupt from the planner's ``on_step`` callback, after a step's records are complete. A second
Ctrl-C interrupts at once; :meth:`StopBetweenSteps.finish` then trims the result to its longest
consistent prefix.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from dataclasses import replace
from types import FrameType
from typing import Any

from vofabrik.errors import InvalidInputError
from vofabrik.trajectory import StepRecord, Trajectory


class StopBetweenSteps:
    """A context manager and ``on_step`` callback for :func:`vofabrik.plan`.

    Args:
        timeout: Wall-clock limit for the run [s] (checked after each step), or None.

    Attributes:
        reason: ``"interrupted"`` (Ctrl-C), ``"timeout"``, or None while the run goes on.
    """

    def __init__(self, timeout: float | None = None):
        if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
            raise InvalidInputError("--timeout", timeout, "must be a finite number of seconds > 0")
        self.timeout = timeout
        self.reason: str | None = None
        self._deadline = math.inf
        self._previous: Any = None

    def __enter__(self) -> StopBetweenSteps:
        if self.timeout is not None:
            self._deadline = time.monotonic() + self.timeout
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        if self.reason == "interrupted":  # the second Ctrl-C: stop now
            raise KeyboardInterrupt
        self.reason = "interrupted"

    def __call__(self, record: StepRecord) -> None:
        if self.reason is None and time.monotonic() > self._deadline:
            self.reason = "timeout"
        if self.reason is not None:
            raise KeyboardInterrupt  # plan() returns the steps so far, partial

    def finish(self, traj: Trajectory) -> Trajectory:
        """``traj`` cut to a consistent prefix when partial, with ``meta["stopped"]`` set."""
        if not traj.partial:
            return traj
        if self.reason is None:
            self.reason = "interrupted"
        n = min(len(traj.positions), len(traj.times), len(traj.steps) + 1)
        return replace(
            traj,
            positions=traj.positions[:n],
            times=traj.times[:n],
            steps=traj.steps[: n - 1],
            meta={**traj.meta, "stopped": self.reason},
        )

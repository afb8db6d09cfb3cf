"""Shared pieces of the speed and scaling benchmarks: machine facts, statistics, doc sections."""

from __future__ import annotations

import os
import platform
import re
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"
RESULTS = ROOT / "benchmarks" / "results"
IMG = ROOT / "docs" / "img"


def cpu() -> str:
    """The CPU model and logical core count, from ``/proc/cpuinfo`` where there is one."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model} ({os.cpu_count()} logical cores)"


def versions() -> dict[str, str]:
    """Versions of python, vofabrik, numpy and numba."""
    import numba

    import vofabrik

    return {
        "python": platform.python_version(),
        "vofabrik": vofabrik.__version__,
        "numpy": np.__version__,
        "numba": numba.__version__,
    }


def source() -> str:
    """The checkout measured: commit, and whether files under ``src`` differ from it."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", "src"], cwd=ROOT, capture_output=True, text=True
        ).stdout.split("\n")
    except OSError:
        return "unknown"
    changed = sorted(line[3:] for line in dirty if line.strip())
    if not head:
        return "unknown"
    return head + (f" with uncommitted changes to {', '.join(changed)}" if changed else "")


def load() -> float:
    """1-minute load average (NaN where the platform has none)."""
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return float("nan")


def probe_ms() -> float:
    """The machine's speed now: the best of 20 runs of a fixed compiled loop (200 000 sines)
    [ms]. On a shared virtual machine the same code runs up to twice as slowly at times (seen
    here: 2.2 to 3.9 ms within a minute, the load average near 0); the probe beside a table says
    which state it was measured in."""
    from numba import njit

    @njit(cache=False)
    def work(n: int) -> float:
        s = 0.0
        for i in range(n):
            s += np.sin(i * 1e-3)
        return s

    work(10)
    best = np.inf
    for _ in range(20):
        t0 = time.perf_counter()
        work(200_000)
        best = min(best, time.perf_counter() - t0)
    return round(1e3 * best, 2)


def meta(command: str, load_start: float, probe_start: float | None = None) -> dict[str, Any]:
    """Facts recorded beside every table (``probe_start``: :func:`probe_ms` at the start)."""
    return {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "command": command,
        "cpu": cpu(),
        "versions": versions(),
        "source": source(),
        "load_average": [load_start, load()],
        "probe_ms": [probe_start, probe_ms()],
    }


def stats_ms(seconds: Sequence[float]) -> dict[str, float]:
    """Median, p95, mean, max and count of durations given in seconds, in milliseconds."""
    a = 1e3 * np.asarray(seconds, dtype=np.float64)
    if a.size == 0:
        nan = float("nan")
        return {"median": nan, "p95": nan, "mean": nan, "max": nan, "n": 0}
    return {
        "median": float(np.median(a)),
        "p95": float(np.percentile(a, 95)),
        "mean": float(a.mean()),
        "max": float(a.max()),
        "n": int(a.size),
    }


def fmt(x: float, digits: int = 3) -> str:
    """A number with ``digits`` significant digits (``—`` for NaN)."""
    if x is None or not np.isfinite(x):
        return "—"
    return f"{x:.{digits}g}" if abs(x) < 10**digits else f"{x:.0f}"


def machine_line(m: dict[str, Any]) -> str:
    """One sentence: when, by which command, on what, at which load."""
    v = ", ".join(f"{k} {val}" for k, val in m["versions"].items())
    la = m["load_average"]
    return (
        f"Measured {m['date']} by `{m['command']}` on {m['cpu']}; {v}; 1-minute load average "
        f"{la[0]} at the start, {la[1]} at the end (2 cores shared with other work: read the times "
        f"as ±30 %, the p95 as worse than a quiet machine's); vofabrik as checked out: "
        f"{m['source']}.{_probe_text(m.get('probe_ms'))}"
    )


def _probe_text(probe: list[float | None] | None) -> str:
    """The CPU probe's sentence (empty for results recorded before it existed)."""
    if not probe or probe[-1] is None:
        return ""
    start = f"{probe[0]} ms at the start, " if probe[0] is not None else ""
    return (
        " CPU probe (`bench_common.probe_ms`, the best of 20 runs of a fixed compiled loop; lower"
        " is faster; 2.2 ms on this AMD EPYC at its quickest, up to 3.9 ms at other times): "
        f"{start}{probe[-1]} ms at the end."
    )


def markers(name: str, script: str) -> tuple[str, str]:
    """Begin and end comments of a generated doc section."""
    return (
        f"<!-- {name}:begin (generated by {script}; edit the script, not this) -->",
        f"<!-- {name}:end -->",
    )


def write_section(name: str, script: str, heading: str, block: str, doc: Path = DOC) -> None:
    """Replace the ``name`` section of ``doc`` between its markers with ``block``.

    Without the markers, appends ``heading`` and the marked block at the end of the file. Text
    outside the markers (e.g. the peers section) is never touched.
    """
    begin, end = markers(name, script)
    text = doc.read_text(encoding="utf-8") if doc.exists() else "# Benchmarks\n"
    body = f"{begin}\n\n{block.strip()}\n\n{end}"
    pattern = re.compile(re.escape(f"<!-- {name}:begin") + r".*?" + re.escape(end), re.DOTALL)
    if pattern.search(text):
        text = pattern.sub(lambda _: body, text, count=1)
    else:
        text = text.rstrip("\n") + f"\n\n{heading}\n\n{body}\n"
    doc.write_text(text, encoding="utf-8")

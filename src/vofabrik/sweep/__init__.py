"""Many planning runs at once: a batch of scenes or goal sets, one table of results.

``vofabrik.sweep.run("sweep.yaml", "results.csv")`` plans every run of a sweep file (see
``docs/sweep.md``) on the local cores or a Ray cluster, appends each finished run to a journal
next to the table, and writes the table (CSV or Parquet) in the sweep file's order. Run again with
the same output, it skips the runs already finished. Nothing in the core imports this package.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from vofabrik.errors import InvalidInputError
from vofabrik.sweep.executors import (
    default_workers,
    in_process,
    probe_address,
    process_pool,
    ray_cluster,
    require_ray,
)
from vofabrik.sweep.runs import SceneChangedError, execute, scene_for
from vofabrik.sweep.spec import RunSpec, Sweep, SweepFileError, load_sweep, sweep_from_dict
from vofabrik.sweep.table import (
    COLUMNS,
    TIMING_COLUMNS,
    Journal,
    MissingExtraError,
    ResultsFileError,
    RunRow,
    RunStatus,
    read_table,
    table_format,
    write_table,
)


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run` did.

    Attributes:
        rows: One row per finished run, in the sweep file's order (those of earlier sweeps too).
        total: Runs in the sweep file.
        ran: Runs planned by this call.
        resumed: Runs found finished in the table or journal, not planned again.
        path: The table written.
    """

    rows: tuple[RunRow, ...]
    total: int
    ran: int
    resumed: int
    path: Path

    @property
    def complete(self) -> bool:
        """Every run of the sweep file has its row."""
        return len(self.rows) == self.total

    @property
    def all_ok(self) -> bool:
        """Complete, and every run reached its goals (and passed the check, when checked)."""
        return self.complete and all(r.ok for r in self.rows)

    def counts(self) -> dict[RunStatus, int]:
        """Rows per status."""
        return {s: sum(r.run_status is s for r in self.rows) for s in RunStatus}


def _finished(out: Path, journal: Journal, resume: bool) -> dict[str, RunRow]:
    """Rows of earlier sweeps with this output: the table's, then the journal's."""
    if not resume:
        journal.remove()
        return {}
    rows = read_table(out) if out.exists() else []
    return {r.run_id: r for r in [*rows, *journal.read()]}


def _progress(total: int, initial: int, quiet: bool):
    if quiet:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        print("vofabrik: no progress bar (tqdm is not installed)", file=sys.stderr)
        return None
    return tqdm(total=total, initial=initial, unit="run", desc="sweep", file=sys.stderr)


def _executor(
    todo: Sequence[RunSpec], workers: int | None, ray_address: str | None
) -> Iterator[RunRow]:
    if ray_address is not None:
        return ray_cluster(todo, ray_address, workers)
    n = min(workers or default_workers(), len(todo))
    return in_process(todo) if n <= 1 else process_pool(todo, n)


def run(
    spec: str | Path | Sweep,
    out_path: str | Path,
    *,
    workers: int | None = None,
    ray_address: str | None = None,
    resume: bool = True,
    quiet: bool = False,
    max_runs: int | None = None,
) -> SweepResult:
    """Plan every run of a sweep; write one table of results.

    Args:
        spec: A sweep file (YAML) or a parsed :class:`Sweep`.
        out_path: The table: ``.csv`` or ``.parquet`` (Parquet needs pyarrow). Each finished run
            is also appended to ``<out_path>.journal`` at once (flushed to disk), which the table
            replaces at the end.
        workers: Local processes (default: the cores this process may use; 1 runs in this
            process). With ``ray_address="local"``: the CPUs of the local Ray instance.
        ray_address: None for local processes; ``"local"`` to start Ray on this machine; else a
            Ray cluster's address (``"auto"``, ``"ray://host:10001"`` ...).
        resume: Skip the runs whose rows are already in the table or journal (by run id).
        quiet: No progress bar (tqdm, on stderr).
        max_runs: Plan at most this many runs now (the rest stay for a later call).

    Returns:
        The :class:`SweepResult`. The table holds every finished run of this sweep file, in the
        file's order, also when the sweep is interrupted (Ctrl-C raises ``KeyboardInterrupt``
        after the table is written). Rows of runs no longer in the sweep file are dropped.

    Raises:
        SweepFileError: a bad sweep file. ``MissingExtraError``: Parquet without pyarrow, Ray
            not installed, or ``check: true`` without the check extra. ``ResultsFileError``: the
            existing table is not a sweep table (``resume=False`` replaces it).
            ``InvalidInputError``: nothing answers at a ``HOST:PORT`` Ray address.
            ``SceneChangedError``: a scene file changed after the sweep file was read (or a
            cluster node has another file at its path); the table of the finished runs is
            written first.
    """
    sweep = spec if isinstance(spec, Sweep) else load_sweep(spec)
    out = Path(out_path)
    table_format(out)
    _check_options(sweep, workers, max_runs, ray_address)
    out.parent.mkdir(parents=True, exist_ok=True)
    journal = Journal(Journal.for_table(out))
    order = {s.run_id: s.index for s in sweep.runs}
    done = {
        k: replace(r, index=order[k])
        for k, r in _finished(out, journal, resume).items()
        if k in order
    }
    resumed = len(done)
    todo = [s for s in sweep.runs if s.run_id not in done]
    if max_runs is not None:
        todo = todo[:max_runs]
    results = _executor(todo, workers, ray_address) if todo else iter(())  # Ray connects here
    bar = _progress(len(sweep.runs), resumed, quiet) if todo else None
    ran = 0
    try:
        for row in results:
            journal.append(row)
            done[row.run_id] = row
            ran += 1
            if bar is not None:
                bar.update(1)
    finally:
        close = getattr(results, "close", None)
        if close is not None:
            close()  # ends the workers (the runs in flight are lost)
        if bar is not None:
            bar.close()
        rows = sorted(done.values(), key=lambda r: r.index)
        write_table(out, rows)
        journal.remove()
    return SweepResult(tuple(rows), len(sweep.runs), ran, resumed, out)


def _check_options(
    sweep: Sweep, workers: int | None, max_runs: int | None, ray_address: str | None
) -> None:
    """Raise on a bad count, a missing extra, or a Ray address where nothing answers."""
    for name, value in (("workers", workers), ("max_runs", max_runs)):
        if value is not None and (
            isinstance(value, bool) or not isinstance(value, int) or value < 1
        ):
            raise InvalidInputError(name, value, "must be a positive integer")
    if sweep.check:
        _check_extra()
    if ray_address is not None:
        ray = require_ray()
        if ray_address != "local" and not ray.is_initialized():
            probe_address(ray_address)  # Ray would wait for an absent cluster without end


def _check_extra() -> None:
    try:
        import coal  # noqa: F401
        import pinocchio  # noqa: F401
    except ImportError as exc:
        raise MissingExtraError(
            f"check: true needs the check extra ({exc.name} is not installed): "
            'pip install "vofabrik[check]"'
        ) from None


__all__ = [
    "COLUMNS",
    "TIMING_COLUMNS",
    "MissingExtraError",
    "ResultsFileError",
    "RunRow",
    "RunSpec",
    "RunStatus",
    "SceneChangedError",
    "Sweep",
    "SweepFileError",
    "SweepResult",
    "execute",
    "load_sweep",
    "read_table",
    "run",
    "scene_for",
    "sweep_from_dict",
    "write_table",
]

"""A sweep's results: one row per run, the CSV / Parquet table and the journal for resuming."""

from __future__ import annotations

import csv
import enum
import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from vofabrik.errors import MissingExtraError, VofabrikError

INSTALL_HINT = 'pip install "vofabrik[sweep]"'


class RunStatus(enum.Enum):
    """A run's overall outcome."""

    OK = "ok"
    """Every goal reached (and, when checked, the FCL check found no violation)."""
    NOT_REACHED = "not_reached"
    """Some goal was not reached (its status says why); the trajectory is still safe."""
    CHECK_FAILED = "check_failed"
    """The independent check found a limit, speed or clearance violation."""
    ERROR = "error"
    """The run's input was bad (e.g. a scene file, or a start in collision): see ``error``."""


@dataclass(frozen=True)
class RunRow:
    """One run's results (one row of the table).

    Attributes:
        index: The run's position in the sweep file (0-based).
        run_id: The run's stable key (see :class:`vofabrik.sweep.spec.RunSpec`).
        scene: The scene as the sweep file names it.
        goals: The run's goals [m], as JSON (``[[x, y, z], ...]``).
        goal_x, goal_y, goal_z: The last goal [m] (the target of a grid run).
        status: :class:`RunStatus` value.
        goal_status: Each goal's status, ``;``-separated (``reached;blocked``).
        reached, goals_total: Goals reached, and in all.
        steps: Planning steps.
        tip_distance_m: Final tip distance to the last goal [m].
        time_median_ms, time_p95_ms: Compute time per step [ms] (vary between runs).
        min_clearance_m: Smallest clearance over the planner's checked motion [m].
        check: ``pass``, ``fail`` (a limit, speed or clearance violation), or empty (not run).
        check_clearance_m: Smallest FCL distance to obstacles or between links [m].
        error: The bad-input message of an ``error`` run, else empty.
        wall_s: Wall time of the run, check included [s] (varies between runs).
        aim: The last goal's direction or orientation and its tolerance as JSON
            (``{"direction": [dx, dy, dz], "angle_tolerance": 0.1}``, or ``"orientation"``:
            ``[w, x, y, z]``), or empty for a position goal.
        angle_error_rad: The tip's final angle error to it [rad]; NaN without one.
    """

    index: int
    run_id: str
    scene: str
    goals: str
    goal_x: float
    goal_y: float
    goal_z: float
    status: str
    goal_status: str
    reached: int
    goals_total: int
    steps: int
    tip_distance_m: float
    time_median_ms: float
    time_p95_ms: float
    min_clearance_m: float
    check: str
    check_clearance_m: float
    error: str
    wall_s: float
    aim: str = ""
    angle_error_rad: float = math.nan

    @property
    def run_status(self) -> RunStatus:
        return RunStatus(self.status)

    @property
    def ok(self) -> bool:
        return self.run_status is RunStatus.OK

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<dict>") -> RunRow:
        """A row from a mapping of column names to values (strings are converted)."""
        missing = [c for c in COLUMNS if c not in data and c not in OPTIONAL_COLUMNS]
        if missing:
            raise ResultsFileError(source, f"missing column {missing[0]!r}")
        try:
            return cls(**{c: _convert(TYPES[c], data[c]) for c in COLUMNS if c in data})
        except (TypeError, ValueError) as exc:
            raise ResultsFileError(source, f"bad value: {exc}") from None


#: Columns whose values vary from one execution of the same run to the next (timings).
TIMING_COLUMNS = ("time_median_ms", "time_p95_ms", "wall_s")
#: Columns a table from an earlier version may lack: such a table still reads (its runs have
#: position goals only).
OPTIONAL_COLUMNS = ("aim", "angle_error_rad")
COLUMNS = tuple(f.name for f in fields(RunRow))
TYPES = {f.name: {"int": int, "float": float, "str": str}[str(f.type)] for f in fields(RunRow)}


class ResultsFileError(VofabrikError, ValueError):
    """An existing results table or journal that is not a sweep's (the message says how)."""

    def __init__(self, source: str, reason: str):
        super().__init__(
            f"{source}: {reason} (not a vofabrik sweep table; --no-resume replaces it)"
        )
        self.source = source


def _convert(kind: type, value: Any) -> Any:
    if kind is str:
        return "" if value is None else str(value)
    if kind is float:
        return math.nan if value is None or value == "" else float(value)
    if isinstance(value, float) and not value.is_integer():
        raise ValueError(f"{value!r} is not an integer")
    return int(value)


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise MissingExtraError(
            f"Parquet tables need pyarrow, which is not installed: {INSTALL_HINT} "
            "(or write a .csv table)"
        ) from None
    return pa, pq


def table_format(path: str | Path) -> str:
    """``"csv"`` or ``"parquet"`` from the file's suffix; raises for any other suffix."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return "csv"
    if suffix in (".parquet", ".pq"):
        _pyarrow()
        return "parquet"
    raise VofabrikError(f"-o {str(path)!r}: the table must end in .csv or .parquet")


def write_table(path: str | Path, rows: list[RunRow]) -> None:
    """Write ``rows`` as CSV or Parquet (by the suffix), atomically (a temporary file renamed)."""
    path = Path(path)
    kind = table_format(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        if kind == "csv":
            with open(tmp, "w", newline="", encoding="utf-8") as f:
                w = csv.writer(f)
                w.writerow(COLUMNS)
                for row in rows:
                    w.writerow([repr(v) if isinstance(v, float) else v for v in astuple(row)])
        else:
            pa, pq = _pyarrow()
            kinds = {int: pa.int64(), float: pa.float64(), str: pa.string()}
            schema = pa.schema([(c, kinds[TYPES[c]]) for c in COLUMNS])
            data = {c: [getattr(r, c) for r in rows] for c in COLUMNS}
            pq.write_table(pa.Table.from_pydict(data, schema=schema), tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # as an ordinary new file (mkstemp makes it 0600)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def astuple(row: RunRow) -> tuple[Any, ...]:
    return tuple(getattr(row, c) for c in COLUMNS)


def read_table(path: str | Path) -> list[RunRow]:
    """The rows of a table written by :func:`write_table` (CSV or Parquet, by the suffix)."""
    path = Path(path)
    if table_format(path) == "csv":
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            return [RunRow.from_dict(d, str(path)) for d in reader]
    _, pq = _pyarrow()
    try:
        table = pq.read_table(path)
    except Exception as exc:
        raise ResultsFileError(str(path), f"cannot read Parquet: {exc}") from None
    return [RunRow.from_dict(d, str(path)) for d in table.to_pylist()]


class Journal:
    """Rows appended one JSON line each, flushed to disk as each run finishes.

    An interrupted sweep (Ctrl-C, a kill, a crash) loses at most the runs in flight: the next
    sweep with the same output reads the journal back. A line cut short by a kill is skipped.
    """

    def __init__(self, path: Path):
        self.path = path
        self._file: Any = None

    @staticmethod
    def for_table(table: Path) -> Path:
        return table.with_name(table.name + ".journal")

    def read(self) -> list[RunRow]:
        if not self.path.exists():
            return []
        rows = []
        for line in self.path.read_text(encoding="utf-8").splitlines():
            try:
                data = json.loads(line)
            except json.JSONDecodeError:
                continue  # cut short by a kill
            if isinstance(data, dict):
                rows.append(RunRow.from_dict(data, str(self.path)))
        return rows

    def append(self, row: RunRow) -> None:
        if self._file is None:
            cut = self.path.exists() and not self.path.read_bytes().endswith(b"\n")
            self._file = open(self.path, "a", encoding="utf-8")
            if cut and self.path.stat().st_size:
                self._file.write("\n")  # end a line a kill cut short
        self._file.write(json.dumps(asdict(row)) + "\n")
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def remove(self) -> None:
        self.close()
        self.path.unlink(missing_ok=True)

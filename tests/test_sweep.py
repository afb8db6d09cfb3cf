"""`vofabrik sweep`: the sweep file, parallel and Ray runs, the table, resuming, exit codes."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import vofabrik
from vofabrik import cli, sweep
from vofabrik.sweep import RunStatus, SweepFileError
from vofabrik.sweep.table import Journal

# the Float Arm straight along +x, a sphere beside its tip; the goals are a few steps away
BASE = """
robot: float_arm
start: extended
obstacles:
  - {center: [2.65, 0.3, 0.0], radius: 0.08}
goals: [[2.4, 0.6, 0.0]]
max_steps: 40
"""

GRID = """
name: small-map
scene: base.yaml
grid:
  x: {min: 2.6, max: 2.7, step: 0.1}
  y: [-0.1, 0.1]
  z: 0.0
overrides: {max_speed: 0.2}
"""


def write(folder: Path, name: str, text: str) -> Path:
    p = folder / name
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sweep")
    write(d, "base.yaml", BASE)
    write(d, "grid.yaml", GRID)
    return d


def fixed(rows) -> list[tuple]:
    """The rows without the timing columns, NaN made comparable."""
    out = []
    for r in rows:
        d = {c: getattr(r, c) for c in sweep.COLUMNS if c not in sweep.TIMING_COLUMNS}
        out.append(
            tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in d.values())
        )
    return out


@pytest.fixture(scope="module")
def serial(folder) -> sweep.SweepResult:
    """The grid sweep on one worker (this process): the reference table."""
    return sweep.run(folder / "grid.yaml", folder / "serial.csv", workers=1, quiet=True)


# ---- the sweep file ----------------------------------------------------------------------------


def test_grid_expands_x_slowest_with_one_run_per_target(folder):
    write(
        folder,
        "big.yaml",
        "scene: base.yaml\n"
        "grid: {x: {min: 2.0, max: 2.3, step: 0.1}, y: {min: -0.2, max: 0.2, count: 3}, z: 0.1}\n",
    )
    s = sweep.load_sweep(folder / "big.yaml")
    targets = [r.goals for r in s.runs]
    xs, ys = [2.0, 2.1, 2.2, 2.3], [-0.2, 0.0, 0.2]
    assert targets == [((x, y, 0.1),) for x in xs for y in ys]
    assert [r.index for r in s.runs] == list(range(12))
    assert len({r.run_id for r in s.runs}) == 12
    write(
        folder,
        "via.yaml",
        "scene: base.yaml\ngrid: {via: [[2.7, 0, 0]], x: 2.6, y: [0, 0.1], z: 0}\n",
    )
    s = sweep.load_sweep(folder / "via.yaml")
    assert [r.goals for r in s.runs] == [((2.7, 0, 0), (2.6, 0, 0)), ((2.7, 0, 0), (2.6, 0.1, 0))]


def test_run_ids_depend_on_the_inputs_not_the_order(folder):
    write(folder, "ab.yaml", "scene: base.yaml\ngoal_sets: [[[2.6, 0, 0]], [[2.7, 0, 0]]]\n")
    write(folder, "ba.yaml", "scene: base.yaml\ngoal_sets: [[[2.7, 0, 0]], [[2.6, 0, 0]]]\n")
    ab, ba = sweep.load_sweep(folder / "ab.yaml"), sweep.load_sweep(folder / "ba.yaml")
    assert [r.run_id for r in ab.runs] == [r.run_id for r in reversed(ba.runs)]
    write(folder, "ab2.yaml", "scene: base.yaml\ngoal_sets: [[[2.6, 0, 0]]]\nmax_speed: 1\n")
    with pytest.raises(SweepFileError, match="max_speed"):
        sweep.load_sweep(folder / "ab2.yaml")
    write(
        folder,
        "ab3.yaml",
        "scene: base.yaml\ngoal_sets: [[[2.6, 0, 0]]]\noverrides: {margin: 0.02}\n",
    )
    assert sweep.load_sweep(folder / "ab3.yaml").runs[0].run_id != ab.runs[0].run_id


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("scene: base.yaml\ngrid: {x: 2.6, y: 0.0}\n", "grid.z"),
        (
            "scene: base.yaml\ngrid: {x: {min: 2.6, max: 2.5, step: 0.1}, y: 0, z: 0}\n",
            "grid.x.max",
        ),
        ("scene: base.yaml\ngrid: {x: {min: 2.6, max: 2.7}, y: 0, z: 0}\n", "grid.x"),
        ("scene: base.yaml\ngrid: {x: [2.6, .nan], y: 0, z: 0}\n", "grid.x[1]"),
        ("scene: base.yaml\ngrid: {x: 2.6, y: 0, z: 0, w: 1}\n", "grid.w"),
        ("scene: base.yaml\ngoal_sets: [[[2.6, 0]]]\n", "goal_sets[0][0]"),
        ("scene: base.yaml\noverrides: {max_speed: -1}\n", "overrides.max_speed"),
        ("scene: base.yaml\noverrides: {speed: 1}\n", "overrides.speed"),
        ("scene: base.yaml\noverrides: {start: {joint_99: 0.1}}\n", "overrides.start.joint_99"),
        ("scene: base.yaml\ncheck: yes please\n", "check"),
        ("scenes: [base.yaml, missing.yaml]\n", "scenes[1]"),
        ("scenes: [base.yaml, base.yaml]\n", "scenes[1]"),
        ("scenes: [base.yaml]\ngrid: {x: 2.6, y: 0, z: 0}\n", "grid"),
        ("scene: cavity-nowhere\n", "scene"),
        ("[1, 2]\n", "(top level)"),
        ("scene: base.yaml\ngrid: {x: 2.6, y: 0, z: 0, direction: [0, 0, 0]}\n", "grid.direction"),
        ("scene: base.yaml\ngrid: {x: 2.6, y: 0, z: 0, direction: [1, 0]}\n", "grid.direction"),
        (
            "scene: base.yaml\ngrid: {x: 2.6, y: 0, z: 0, angle_tolerance: 0.1}\n",
            "grid.angle_tolerance",
        ),
        (
            "scene: base.yaml\n"
            "grid: {x: 2.6, y: 0, z: 0, direction: [1, 0, 0], angle_tolerance: 4}\n",
            "grid.angle_tolerance",
        ),
        (
            "scene: base.yaml\n"
            "grid: {x: 2.6, y: 0, z: 0, direction: [1, 0, 0], angle_tolerance: 0}\n",
            "grid.angle_tolerance",
        ),
    ],
)
def test_bad_sweep_files_name_the_field(folder, text, field):
    p = write(folder, "bad.yaml", text)
    with pytest.raises(SweepFileError) as info:
        sweep.load_sweep(p)
    assert info.value.field == field
    assert isinstance(info.value, ValueError) and str(p) in str(info.value)


def test_overrides_reach_the_runs_scene(folder):
    write(folder, "ov.yaml", "scene: base.yaml\ngoal_sets: [[[2.6, 0, 0]]]\n"
          "overrides: {max_speed: 0.2, start: {joint_2: 0.1}, margin: 0.02}\n")  # fmt: skip
    (spec,) = sweep.load_sweep(folder / "ov.yaml").runs
    scene = sweep.scene_for(spec)
    assert scene.max_speed == 0.2 and scene.margin == 0.02
    assert scene.start[1] == 0.1 and np.all(scene.start[2:] == 0.0)
    assert scene.goals.tolist() == [[2.6, 0.0, 0.0]]


def test_position_runs_keep_the_run_ids_older_tables_hold():
    """Run ids written by earlier versions (before grids took a direction) still match, so a
    table from then resumes: the ids of these runs as the sweep code of 8317df9 made them."""
    grid = {"scene": "cavity-extended", "grid": {"x": [2.6, 2.7], "y": 0, "z": 0.1},
            "overrides": {"max_steps": 150}}  # fmt: skip
    assert [r.run_id for r in sweep.sweep_from_dict(grid).runs] == [
        "f459978a9b57843a",
        "d9249955b30f8012",
    ]
    sets = {"scene": "cavity-extended", "goal_sets": [[[2.6, 0, 0]]]}
    assert [r.run_id for r in sweep.sweep_from_dict(sets).runs] == ["378b2161a3d168ef"]
    aimed = sweep.sweep_from_dict({**grid, "grid": {**grid["grid"], "direction": [1, 0, 0]}})
    assert aimed.runs[0].run_id not in ("f459978a9b57843a", "d9249955b30f8012")


def test_a_grid_with_a_direction_plans_direction_goals_and_reports_the_angle(folder, tmp_path):
    """``grid.direction``: every target is a direction goal (the ``via`` goals stay positions);
    the row has the direction and the tip's final angle error, the same as planning that scene
    directly; ``ok`` only when the angle is within the tolerance too."""
    write(
        folder,
        "aim.yaml",
        "scene: base.yaml\ngrid: {via: [[2.7, 0, 0]], x: 2.6, y: [0.0, 0.1], z: 0,\n"
        "  direction: [2, 0, 0], angle_tolerance: 0.1}\noverrides: {max_speed: 0.2}\n",
    )
    s = sweep.load_sweep(folder / "aim.yaml")
    assert [r.aims for r in s.runs] == [(None, ("direction", (1.0, 0.0, 0.0), 0.1))] * 2
    spec = s.runs[0]
    scene = sweep.scene_for(spec)
    assert scene.goal(0) is None  # the via goal
    goal = scene.goal(1)
    assert goal is not None and goal.direction.tolist() == [1.0, 0.0, 0.0]
    assert goal.angle_tolerance == 0.1 and goal.position.tolist() == [2.6, 0.0, 0.0]
    result = sweep.run(folder / "aim.yaml", tmp_path / "aim.csv", workers=1, quiet=True)
    for spec, row in zip(s.runs, result.rows):
        direct = vofabrik.plan(sweep.scene_for(spec))
        assert json.loads(row.aim) == {"direction": [1.0, 0.0, 0.0], "angle_tolerance": 0.1}
        assert row.angle_error_rad == direct.goals[-1].angle_error
        assert row.ok == direct.all_reached
        assert row.ok == (row.angle_error_rad <= 0.1 and row.reached == 2)
    assert any(r.ok for r in result.rows)  # (else the comparison above proves little)
    again = sweep.read_table(tmp_path / "aim.csv")
    assert fixed(again) == fixed(result.rows)


def test_goal_sets_take_goals_with_a_direction_or_an_orientation_as_scene_files_do(folder):
    """A goal set's goal may be a mapping as in a scene file (``position`` with ``direction``,
    ``orientation`` or ``rpy`` and ``angle_tolerance``); each run's scene has those goals, the
    row the last one's aim; a bad one names its field in the sweep file."""
    write(
        folder,
        "sets.yaml",
        "scene: base.yaml\ngoal_sets:\n"
        "  - [[2.6, 0, 0]]\n"
        "  - [[2.7, 0, 0], {position: [2.6, 0, 0], direction: [0, 0, -2], angle_tolerance: 0.2}]\n"
        "  - [{position: [2.6, 0, 0], orientation: [1, 0, 0, 0]}, [2.7, 0, 0]]\n",
    )
    s = sweep.load_sweep(folder / "sets.yaml")
    assert [r.goals for r in s.runs] == [
        ((2.6, 0.0, 0.0),),
        ((2.7, 0.0, 0.0), (2.6, 0.0, 0.0)),
        ((2.6, 0.0, 0.0), (2.7, 0.0, 0.0)),
    ]
    assert s.runs[0].aims is None
    assert s.runs[1].aims == (None, ("direction", (0.0, 0.0, -1.0), 0.2))
    assert s.runs[2].aims == (("orientation", (1.0, 0.0, 0.0, 0.0), 0.05), None)
    down = sweep.scene_for(s.runs[1]).goal(1)
    assert down is not None and down.direction.tolist() == [0.0, 0.0, -1.0]
    turned = sweep.scene_for(s.runs[2]).goal(0)
    assert turned is not None and turned.orientation.tolist() == [1.0, 0.0, 0.0, 0.0]
    assert sweep.scene_for(s.runs[2]).goal(1) is None
    assert len({r.run_id for r in s.runs}) == 3
    rows = [sweep.execute(r) for r in s.runs]
    assert [r.aim for r in rows[:2]] == [
        "",
        '{"direction": [0.0, 0.0, -1.0], "angle_tolerance": 0.2}',
    ]
    assert rows[2].aim == "" and math.isnan(rows[2].angle_error_rad)
    assert (
        rows[1].angle_error_rad == vofabrik.plan(sweep.scene_for(s.runs[1])).goals[-1].angle_error
    )
    for text, field in (
        ("[{position: [2.6, 0, 0], direction: [0, 0, 0]}]", "goal_sets[0][0].direction"),
        ("[[2.7, 0, 0], {direction: [1, 0, 0]}]", "goal_sets[0][1].position"),
        ("[{position: [2.6, 0, 0], angle_tolerance: 0.1}]", "goal_sets[0][0].angle_tolerance"),
    ):
        p = write(folder, "bad_sets.yaml", f"scene: base.yaml\ngoal_sets:\n  - {text}\n")
        with pytest.raises(SweepFileError) as info:
            sweep.load_sweep(p)
        assert info.value.field == field


def test_a_grid_over_a_scene_with_goal_directions_drops_them_with_its_goals():
    """The base scene's goals are not used, nor their directions: a grid without a direction
    plans position goals (before, the base's two directions met the run's one goal and the run
    was refused)."""
    base = Path(__file__).parents[1] / "examples" / "look_down.yaml"
    assert any(vofabrik.load_scene(base).orientations)
    s = sweep.sweep_from_dict({"scene": str(base), "grid": {"x": 2.5, "y": 0, "z": 0}})
    scene = sweep.scene_for(s.runs[0])
    assert scene.orientations == () and scene.goals.tolist() == [[2.5, 0.0, 0.0]]


def test_a_table_written_before_the_direction_columns_still_resumes(folder, serial, tmp_path):
    """A CSV without the ``aim`` and ``angle_error_rad`` columns (as written before they
    existed) reads with them empty, and a sweep over it plans nothing again."""
    import csv

    new = tmp_path / "old.csv"
    with open(folder / "serial.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    keep = [c for c in rows[0] if c not in ("aim", "angle_error_rad")]
    assert len(keep) == len(rows[0]) - 2
    with open(new, "w", newline="") as f:
        w = csv.DictWriter(f, keep, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    old = sweep.read_table(new)
    assert [r.aim for r in old] == [""] * len(rows)
    assert all(math.isnan(r.angle_error_rad) for r in old)
    again = sweep.run(folder / "grid.yaml", new, workers=1, quiet=True)
    assert (again.ran, again.resumed) == (0, len(rows))
    assert fixed(again.rows) == fixed(serial.rows)


# ---- runs and the table ------------------------------------------------------------------------


def test_serial_sweep_plans_every_run_in_file_order(serial):
    assert serial.complete and serial.ran == 4 and serial.resumed == 0
    rows = serial.rows
    assert [r.index for r in rows] == [0, 1, 2, 3]
    assert [(r.goal_x, r.goal_y) for r in rows] == [
        (2.6, -0.1),
        (2.6, 0.1),
        (2.7, -0.1),
        (2.7, 0.1),
    ]
    for r in rows:
        assert r.status == "ok" and r.goal_status == "reached" and r.reached == 1
        assert r.tip_distance_m <= 0.005 and r.steps > 0
        assert r.min_clearance_m >= 0.01  # the scene's margin
    assert not Journal.for_table(serial.path).exists()  # the table replaced it


def test_two_workers_give_the_same_table_as_one(folder, serial):
    par = sweep.run(folder / "grid.yaml", folder / "par.csv", workers=2, quiet=True)
    assert par.ran == 4
    assert fixed(par.rows) == fixed(serial.rows)
    assert fixed(sweep.read_table(folder / "par.csv")) == fixed(serial.rows)


def test_csv_and_parquet_round_trip(folder, serial, tmp_path):
    rows = [*serial.rows, replace(serial.rows[0], run_id="x", error='a, "quoted"\nline', check="")]
    sweep.write_table(tmp_path / "t.csv", rows)
    timings = [[getattr(r, c) for c in sweep.TIMING_COLUMNS] for r in rows]
    back = sweep.read_table(tmp_path / "t.csv")
    assert fixed(back) == fixed(rows)  # floats bit for bit, NaN as NaN
    assert [[getattr(r, c) for c in sweep.TIMING_COLUMNS] for r in back] == timings
    pytest.importorskip("pyarrow")
    sweep.write_table(tmp_path / "t.parquet", rows)
    back = sweep.read_table(tmp_path / "t.parquet")
    assert fixed(back) == fixed(rows)
    assert [[getattr(r, c) for c in sweep.TIMING_COLUMNS] for r in back] == timings


def test_a_bad_run_becomes_an_error_row_and_the_others_go_on(folder):
    write(folder, "colliding.yaml", BASE.replace("[2.65, 0.3, 0.0]", "[1.0, 0.0, 0.0]"))
    write(folder, "broken.yaml", "robot: float_arm\ngoals: [[1, 2]]\n")
    write(folder, "list.yaml", "scenes: [colliding.yaml, broken.yaml, base.yaml]\n")
    res = sweep.run(folder / "list.yaml", folder / "list.csv", workers=1, quiet=True)
    collide, broken, ok = res.rows
    assert collide.status == broken.status == "error"
    assert "start" in collide.error and "collision" in collide.error
    assert "goals[0]" in broken.error
    assert ok.status in ("ok", "not_reached") and ok.error == "" and ok.steps > 0
    assert not res.all_ok
    # error rows are finished runs: a rerun plans nothing again
    again = sweep.run(folder / "list.yaml", folder / "list.csv", workers=1, quiet=True)
    assert again.ran == 0 and again.resumed == 3


def test_resume_after_a_run_limit_plans_exactly_the_rest(folder, serial):
    out = folder / "new" / "folder" / "limited.csv"  # made as needed
    first = sweep.run(folder / "grid.yaml", out, workers=1, quiet=True, max_runs=3)
    assert (first.ran, len(first.rows), first.complete) == (3, 3, False)
    rest = sweep.run(folder / "grid.yaml", out, workers=1, quiet=True)
    assert (rest.ran, rest.resumed) == (1, 3)
    assert fixed(rest.rows) == fixed(serial.rows)
    # a reordered sweep file keeps its run ids: nothing to plan, the table in the new order
    write(folder, "grid_rev.yaml", GRID.replace("[-0.1, 0.1]", "[0.1, -0.1]"))
    rev = sweep.run(folder / "grid_rev.yaml", out, workers=1, quiet=True)
    assert (rev.ran, rev.resumed) == (0, 4)
    assert [r.goal_y for r in rev.rows] == [0.1, -0.1, 0.1, -0.1]
    assert [r.index for r in rev.rows] == [0, 1, 2, 3]


#: The sweep of the kill test: the small grid's 4 runs under a name of its own.
KILL_GRID = GRID.replace("name: small-map", "name: kill-map")

#: A sweep in this process (``--workers 1``) whose third run waits, before it starts, until
#: its stdin closes: the test kills it there, after exactly two rows reached the journal.
KILL_SCRIPT = """
import sys
from vofabrik import cli
from vofabrik.sweep import executors
real, n = executors.execute, [0]
def execute(spec):
    n[0] += 1
    if n[0] == 3:
        print("third run", flush=True)
        sys.stdin.read()
    return real(spec)
executors.execute = execute
sys.exit(cli.main(["sweep", sys.argv[1], "-o", sys.argv[2], "--workers", "1", "--quiet"]))
"""


def test_a_killed_sweep_loses_only_the_runs_in_flight(folder):
    """kill -9 after two rows reached the journal; the rerun plans exactly the missing runs."""
    grid = write(folder, "kill-grid.yaml", KILL_GRID)
    assert len(sweep.load_sweep(grid).runs) == 4
    out = folder / "killed.csv"
    journal = Journal.for_table(out)
    env = {**os.environ, "PYTHONPATH": str(Path(sweep.__file__).parents[2])}
    p = subprocess.Popen(
        [sys.executable, "-c", KILL_SCRIPT, str(grid), str(out)],
        env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        text=True,
    )  # fmt: skip
    try:
        assert p.stdout is not None and p.stdout.readline().strip() == "third run"
        p.send_signal(signal.SIGKILL)
    finally:
        p.kill()
        p.wait()
        for f in (p.stdin, p.stdout):
            if f is not None:
                f.close()
    assert p.returncode == -signal.SIGKILL
    assert not out.exists()
    finished = {r.run_id for r in Journal(journal).read()}
    assert len(finished) == 2
    with journal.open("a") as f:
        f.write('{"index": 3, "run_id": "cut sh')  # a line a kill cut short is skipped
    rest = sweep.run(grid, out, workers=1, quiet=True)
    assert rest.resumed == 2 and rest.ran == 2
    whole = sweep.run(grid, folder / "kill-serial.csv", workers=1, quiet=True)
    assert fixed(rest.rows) == fixed(whole.rows)
    assert not journal.exists()


def test_an_edited_scene_file_is_read_again_in_the_same_process(folder):
    """The worker's scene cache is keyed by the file's content, as the run id is."""
    write(folder, "edited.yaml", BASE)
    write(folder, "edit.yaml", "scene: edited.yaml\ngoal_sets: [[[2.6, 0, 0]]]\n")
    first = sweep.run(folder / "edit.yaml", folder / "edit.csv", workers=1, quiet=True)
    assert first.rows[0].steps > 3
    write(folder, "edited.yaml", BASE.replace("max_steps: 40", "max_steps: 3"))
    second = sweep.run(folder / "edit.yaml", folder / "edit.csv", workers=1, quiet=True)
    assert second.ran == 1 and second.rows[0].run_id != first.rows[0].run_id
    assert second.rows[0].steps <= 3 and second.rows[0].status == "not_reached"
    # edited between reading the sweep file and planning: refused, not planned
    write(folder, "edited.yaml", BASE.replace("max_steps: 40", "max_steps: 5"))
    spec = sweep.load_sweep(folder / "edit.yaml")
    write(folder, "edited.yaml", BASE.replace("max_steps: 40", "max_steps: 4"))
    with pytest.raises(sweep.SceneChangedError, match=r"edited\.yaml.*run the sweep again"):
        sweep.run(spec, folder / "edit2.csv", workers=1, quiet=True)
    assert sweep.read_table(folder / "edit2.csv") == []


def test_no_resume_plans_everything_again(folder, serial):
    out = folder / "again.csv"
    sweep.write_table(out, list(serial.rows[:2]))
    res = sweep.run(folder / "grid.yaml", out, workers=1, quiet=True, resume=False)
    assert res.ran == 4 and res.resumed == 0


def test_a_foreign_table_is_refused(folder):
    out = write(folder, "foreign.csv", "a,b\n1,2\n")
    with pytest.raises(sweep.ResultsFileError, match="missing column"):
        sweep.run(folder / "grid.yaml", out, workers=1, quiet=True)


# ---- Ray ---------------------------------------------------------------------------------------


def test_ray_gives_the_same_rows_as_local_processes(folder, serial):
    """On a local Ray instance (Ray 2.x removed ``local_mode``): the first two runs."""
    ray = pytest.importorskip("ray")
    write(folder, "two.yaml", GRID.replace("step: 0.1", "step: 0.2"))
    try:
        res = sweep.run(folder / "two.yaml", folder / "ray.csv", ray_address="local", workers=1,
                        quiet=True)  # fmt: skip
    finally:
        ray.shutdown()
    assert res.ran == 2
    assert fixed(res.rows) == fixed(serial.rows[:2])


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def session_pids(sid: int) -> list[int]:
    """The live (not zombie) processes of session ``sid``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        state, _ppid, _pgrp, session = stat[stat.rindex(")") + 2 :].split()[:4]
        if int(session) == sid and state != "Z":
            pids.append(int(entry.name))
    return pids


def _stop_with_parent() -> None:
    """In the child: SIGTERM when the parent (pytest) dies, even by SIGKILL (Linux prctl)."""
    import ctypes

    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG


@pytest.fixture(params=["gcs", "client"])
def ray_head(request):
    """A single-node Ray cluster of 1 CPU in its own process session; yields its address: the
    head's ``HOST:PORT`` (``gcs``) or its Ray Client server's ``ray://HOST:PORT`` (``client``,
    which needs ``grpcio``, the ``ray[client]`` extra).

    ``ray start --head --block`` runs in a fresh folder (its session files and the cwd of its
    workers). It is stopped through its own process (SIGTERM: it ends what it started), then
    any process left in its session is killed by id; never ``ray stop``, which would end every
    Ray process on the machine. If pytest itself is killed, ``ray start`` gets SIGTERM too.
    """
    ray = pytest.importorskip("ray")
    if request.param == "client":
        pytest.importorskip("grpc", reason="ray:// needs grpcio (pip install 'ray[client]')")
    exe = Path(sys.executable).parent / "ray"
    if not exe.is_file():
        pytest.skip(f"no ray command next to {sys.executable}")
    if not Path("/proc/self/stat").exists():
        pytest.skip("needs /proc to check that no cluster process is left")
    tmp = Path(tempfile.mkdtemp(prefix="vfray"))  # short: Ray's socket paths have a length limit
    port, client_port = free_port(), free_port()
    env = {**os.environ, "PYTHONPATH": str(Path(sweep.__file__).parents[2])}  # this vofabrik
    log = (tmp / "head.log").open("w")
    head = subprocess.Popen(
        [str(exe), "start", "--head", "--block", f"--port={port}", "--num-cpus=1",
         "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={tmp}",
         f"--dashboard-agent-listen-port={free_port()}", f"--ray-client-server-port={client_port}"],
        cwd=tmp, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        preexec_fn=_stop_with_parent,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not (tmp / "ray_current_cluster").exists():  # written once the node is up
            if head.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"ray start failed:\n{(tmp / 'head.log').read_text()[-3000:]}")
            time.sleep(0.1)
        if request.param == "client":
            # the client server starts after the node's address file is written: wait for it
            while True:
                try:
                    socket.create_connection(("127.0.0.1", client_port), timeout=1.0).close()
                    break
                except OSError:
                    if head.poll() is not None or time.monotonic() > deadline:
                        pytest.fail(f"no client server:\n{(tmp / 'head.log').read_text()[-3000:]}")
                    time.sleep(0.1)
            yield f"ray://127.0.0.1:{client_port}"
        else:
            yield f"127.0.0.1:{port}"
    finally:
        if ray.is_initialized():
            ray.shutdown()
        head.terminate()
        deadline = time.monotonic() + 30
        while session_pids(head.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        for pid in session_pids(head.pid):
            os.kill(pid, signal.SIGKILL)
        head.wait(timeout=10)
        log.close()
        time.sleep(0.2)
        left = session_pids(head.pid)
        shutil.rmtree(tmp, ignore_errors=True)
        assert not left, f"Ray processes left behind: {left}"


def test_a_ray_cluster_gives_the_same_rows_and_resumes(folder, ray_head, monkeypatch, capsys):
    """``--ray ADDRESS``: a cluster started apart, whose workers run in another folder.

    The sweep file is named relative to the driver's cwd, the scene relative to the sweep file
    and the point cloud relative to the scene: the workers load each by its absolute path.
    """
    ray = pytest.importorskip("ray")
    folder = folder / ("client" if ray_head.startswith("ray://") else "gcs")  # one per address
    nested = folder / "nested"
    nested.mkdir(parents=True)
    (nested / "cloud.xyz").write_text("2.65 0.3 0.0\n2.65 0.32 0.0\n")
    obstacle = "  - {type: points, file: cloud.xyz, radius: 0.08}"
    write(nested, "cloud_base.yaml", BASE.replace("  - {center: [2.65, 0.3, 0.0], radius: 0.08}",
                                                  obstacle))  # fmt: skip
    write(folder, "cluster.yaml", "scene: nested/cloud_base.yaml\noverrides: {max_speed: 0.2}\n"
          "goal_sets: [[[2.6, -0.1, 0.0]], [[2.7, 0.1, 0.0]]]\n")  # fmt: skip
    local = sweep.run(folder / "cluster.yaml", folder / "cluster_local.csv", workers=1,
                      quiet=True)  # fmt: skip
    assert [r.status for r in local.rows] == ["ok", "ok"]
    if ray.is_initialized():  # run() would use a session left by another test as it is
        ray.shutdown()
    monkeypatch.chdir(folder)
    cmd = ["sweep", "cluster.yaml", "--ray", ray_head, "--quiet", "-o"]
    assert cli.main([*cmd, "cluster.csv"]) == 0
    assert "2/2 runs finished (2 ok); 2 planned now, 0 from earlier" in capsys.readouterr().out
    assert not ray.is_initialized()  # the sweep closed its connection
    assert fixed(sweep.read_table(folder / "cluster.csv")) == fixed(local.rows)
    # resuming: the journal an interrupted sweep leaves, with run 0; its row is kept as it is
    seeded = replace(local.rows[0], wall_s=-1.0)
    journal = Journal(Journal.for_table(folder / "resumed.csv"))
    journal.append(seeded)
    journal.close()
    assert cli.main([*cmd, "resumed.csv"]) == 0
    assert "1 planned now, 1 from earlier" in capsys.readouterr().out
    rows = sweep.read_table(folder / "resumed.csv")
    assert fixed(rows) == fixed(local.rows) and rows[0].wall_s == -1.0 and rows[1].wall_s > 0
    assert not Journal.for_table(folder / "resumed.csv").exists()
    # a scene file edited after the sweep file was read: the task refuses it, the sweep stops
    spec = sweep.load_sweep("cluster.yaml")
    write(nested, "cloud_base.yaml", BASE.replace("max_steps: 40", "max_steps: 41"))
    with pytest.raises(sweep.SceneChangedError, match="cloud_base.yaml") as info:
        sweep.run(spec, folder / "changed.csv", ray_address=ray_head, quiet=True)
    assert type(info.value) is sweep.SceneChangedError  # the error itself, not Ray's wrapper
    assert str(info.value).startswith(spec.runs[0].scene_ref)  # its message, no task traceback
    assert sweep.read_table(folder / "changed.csv") == []


class _FakeRay:
    """``ray.init`` that fails ``failures`` times with ``error``, then connects."""

    def __init__(self, failures: int, error: Exception) -> None:
        self.failures, self.error, self.calls, self.connected = failures, error, 0, False

    def init(self, address: str, log_to_driver: bool) -> None:
        self.calls += 1
        if self.calls <= self.failures:
            raise self.error
        self.connected = True

    def is_initialized(self) -> bool:
        return self.connected

    def shutdown(self) -> None:
        self.connected = False


@pytest.mark.parametrize(
    ("address", "failures", "message", "calls", "raises"),
    [
        ("ray://h:1", 2, "Initialization failure from server: x", 3, False),
        ("ray://h:1", 3, "Initialization failure from server: x", 3, True),
        ("h:1", 1, "Initialization failure from server: x", 1, True),  # not a client address
        ("ray://h:1", 1, "something else", 1, True),
    ],
)
def test_a_ray_client_connection_is_retried_only_when_its_session_fails_to_start(
    monkeypatch, address, failures, message, calls, raises
):
    from vofabrik.sweep import executors

    monkeypatch.setattr(executors, "CLIENT_RETRY_S", 0.0)
    fake = _FakeRay(failures, ConnectionAbortedError(message))
    if raises:
        with pytest.raises(ConnectionAbortedError, match=message):
            executors._connect(fake, address)
    else:
        executors._connect(fake, address)
    assert fake.calls == calls and fake.connected is not raises


def test_an_absent_ray_cluster_is_a_clear_error(folder, capsys):
    pytest.importorskip("ray")
    out = folder / "absent.csv"
    args = ["sweep", str(folder / "grid.yaml"), "-o", str(out), "--quiet"]
    assert cli.main([*args, "--ray", f"127.0.0.1:{free_port()}"]) == 2  # nothing listens
    err = capsys.readouterr().err
    assert "ray_address" in err and "no Ray cluster answers there" in err
    assert not out.exists()


# ---- the command line --------------------------------------------------------------------------


def test_cli_exit_codes(folder, serial, capsys):
    # 0: every run reached its goals (all resumed from the serial table's copy here)
    out = folder / "cli.csv"
    sweep.write_table(out, list(serial.rows))
    assert cli.main(["sweep", str(folder / "grid.yaml"), "-o", str(out), "--quiet"]) == 0
    assert "4/4 runs finished (4 ok); 0 planned now, 4 from earlier" in capsys.readouterr().out
    # 1: a target out of reach
    write(folder, "far.yaml", "scene: base.yaml\ngoal_sets: [[[2.6, 0, 0]], [[3.5, 0, 0]]]\n"
          "check: true\n")  # fmt: skip
    pytest.importorskip("coal")
    assert cli.main(["sweep", str(folder / "far.yaml"), "-o", str(folder / "far.csv"),
                     "--quiet", "--workers", "1"]) == 1  # fmt: skip
    near, far = sweep.read_table(folder / "far.csv")
    assert (near.status, near.check) == ("ok", "pass") and near.check_clearance_m >= 0.01
    assert (far.status, far.goal_status, far.steps) == ("not_reached", "unreachable", 0)
    # 1 too: runs left by --max-runs
    assert cli.main(["sweep", str(folder / "grid.yaml"), "-o", str(folder / "m.csv"),
                     "--quiet", "--max-runs", "1"]) == 1  # fmt: skip
    capsys.readouterr()
    # 2: a bad sweep file, one line naming the field; a bad suffix
    bad = write(folder, "bad2.yaml", "scene: base.yaml\ngrid: {x: 1, y: 2}\n")
    assert cli.main(["sweep", str(bad), "-o", str(folder / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "grid.z" in err
    assert cli.main(["sweep", str(folder / "grid.yaml"), "-o", str(folder / "x.txt")]) == 2
    assert ".csv or .parquet" in capsys.readouterr().err


def test_statuses_are_the_documented_ones():
    assert [s.value for s in RunStatus] == ["ok", "not_reached", "check_failed", "error"]


def test_missing_extras_are_clear_errors(folder, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # import pyarrow now fails
    with pytest.raises(sweep.MissingExtraError, match=r"pyarrow.*vofabrik\[sweep\]"):
        sweep.run(folder / "grid.yaml", folder / "t.parquet", workers=1, quiet=True)
    monkeypatch.setitem(sys.modules, "ray", None)
    args = ["sweep", str(folder / "grid.yaml"), "-o", str(folder / "t.csv"), "--ray", "--quiet"]
    assert cli.main(args) == 2
    assert "needs Ray" in capsys.readouterr().err
    assert not (folder / "t.csv").exists()


def test_the_example_maps_load_as_documented():
    root = Path(__file__).parents[1] / "examples"
    direct = sweep.load_sweep(root / "cavity_reach.yaml")
    via = sweep.load_sweep(root / "cavity_reach_via.yaml")
    assert len(direct.runs) == len(via.runs) == 27 and direct.check and via.check
    assert direct.runs[0].goals == ((1.8, -0.3, -0.3),)
    assert via.runs[-1].goals == ((2.3, 0.0, 0.0), (2.6, 0.3, 0.3))
    aimed = sweep.load_sweep(root / "cavity_look_along.yaml")
    assert len(aimed.runs) == 9 and aimed.check
    assert {r.aims for r in aimed.runs} == {(("direction", (1.0, 0.0, 0.0), 0.1),)}

"""Sensed scenes: point-cloud files, the voxel cover, and planning against changing frames."""

from __future__ import annotations

import struct
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

import vofabrik
from vofabrik import GoalMethod, GoalStatus
from vofabrik.geometry.cover import voxel_spheres
from vofabrik.geometry.voxel import occupied_voxels
from vofabrik.scene import Scene
from vofabrik.scene.cloud_io import (
    NonFinite,
    PointFileError,
    finite_points,
    load_points,
    read_points,
)
from vofabrik.scene.sensed import Sensor

# ---- files ---------------------------------------------------------------------------------------


def _pcd_header(n: int, data: str, fields=("x", "y", "z"), size=4, typ="F") -> bytes:
    k = len(fields)
    return (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {' '.join(fields)}\nSIZE {' '.join([str(size)] * k)}\n"
        f"TYPE {' '.join([typ] * k)}\nCOUNT {' '.join(['1'] * k)}\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA {data}\n"
    ).encode()


def _lzf_literal(data: bytes) -> bytes:
    """LZF stream of literal runs only (valid LZF, what a compressor gives random bytes)."""
    out = bytearray()
    for i in range(0, len(data), 32):
        chunk = data[i : i + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


@pytest.fixture
def cloud(rng) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, (50, 3)).astype(np.float32).astype(np.float64)


def test_npy(tmp_path: Path, cloud: np.ndarray):
    p = tmp_path / "c.npy"
    np.save(p, np.hstack([cloud, np.ones((50, 1))]))  # extra columns (intensity) ignored
    assert np.array_equal(read_points(p), cloud)


@pytest.mark.parametrize("encoding", ["ascii", "binary"])
def test_ply(tmp_path: Path, cloud: np.ndarray, encoding: str):
    import trimesh

    p = tmp_path / "c.ply"
    p.write_bytes(trimesh.exchange.ply.export_ply(trimesh.PointCloud(cloud), encoding=encoding))
    assert np.allclose(read_points(p), cloud, atol=1e-7)


def test_pcd_ascii_with_extra_fields(tmp_path: Path, cloud: np.ndarray):
    p = tmp_path / "c.pcd"
    rows = "\n".join(f"{i} {x!r} {y!r} {z!r}" for i, (x, y, z) in enumerate(cloud.tolist()))
    p.write_bytes(_pcd_header(50, "ascii", ("rgb", "x", "y", "z")) + rows.encode())
    assert np.array_equal(read_points(p), cloud)


def test_pcd_binary(tmp_path: Path, cloud: np.ndarray):
    p = tmp_path / "c.pcd"
    data = np.hstack([cloud, np.zeros((50, 1))]).astype("<f4").tobytes()
    p.write_bytes(_pcd_header(50, "binary", ("x", "y", "z", "intensity")) + data)
    assert np.array_equal(read_points(p), cloud)


def test_pcd_binary_compressed(tmp_path: Path, cloud: np.ndarray):
    p = tmp_path / "c.pcd"
    plain = np.ascontiguousarray(cloud.T).astype("<f4").tobytes()  # field-major: x..., y..., z...
    packed = _lzf_literal(plain)
    body = struct.pack("<II", len(packed), len(plain)) + packed
    p.write_bytes(_pcd_header(50, "binary_compressed") + body)
    assert np.array_equal(read_points(p), cloud)


def test_lzf_back_reference(tmp_path: Path):
    # literal "abcd" then a back-reference copying 8 bytes from 4 back (overlapping): 12 bytes
    stream = bytes([3]) + b"abcd" + bytes([(6 << 5) | 0, 3])
    from vofabrik.scene.cloud_io import _lzf_decompress

    assert _lzf_decompress(stream, 12, "t") == b"abcdabcdabcd"
    with pytest.raises(PointFileError, match="LZF"):
        _lzf_decompress(stream, 13, "t")


@pytest.mark.parametrize(
    ("content", "field"),
    [
        (b"VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 1\nDATA ascii\n1 2\n", "FIELDS"),
        (
            b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n",
            "POINTS",
        ),
        (b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA binary\n\0\0", "DATA"),
        (b"VERSION 0.7\nFIELDS x y z\nSIZE 3 4 4\nTYPE F F F\nPOINTS 1\nDATA binary\n", "TYPE"),
        (b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA lzma\n", "DATA"),
        (b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS one\nDATA ascii\n", "POINTS"),
        (b"VERSION 0.7\nFIELDS x y z\n", "DATA"),
    ],
)
def test_pcd_errors_name_the_field(tmp_path: Path, content: bytes, field: str):
    p = tmp_path / "bad.pcd"
    p.write_bytes(content)
    with pytest.raises(PointFileError) as err:
        read_points(p)
    assert err.value.field == field
    assert str(p) in str(err.value)


def test_file_errors(tmp_path: Path):
    with pytest.raises(PointFileError, match="no such file"):
        read_points(tmp_path / "missing.npy")
    (tmp_path / "c.las").write_bytes(b"")
    with pytest.raises(PointFileError, match="must end in"):
        read_points(tmp_path / "c.las")
    np.save(tmp_path / "flat.npy", np.zeros(6))
    with pytest.raises(PointFileError) as err:
        read_points(tmp_path / "flat.npy")
    assert err.value.field == "shape"
    (tmp_path / "junk.ply").write_bytes(b"ply\nformat nonsense\n")
    with pytest.raises(PointFileError, match="junk.ply"):
        read_points(tmp_path / "junk.ply")
    (tmp_path / "text.npy").write_text("not numpy")
    with pytest.raises(PointFileError, match="text.npy"):
        read_points(tmp_path / "text.npy")


def test_non_finite_dropped_or_refused(tmp_path: Path, cloud: np.ndarray):
    bad = cloud.copy()
    bad[[3, 7], 1] = np.nan
    bad[9, 0] = np.inf
    np.save(tmp_path / "nan.npy", bad)
    pts, dropped = load_points(tmp_path / "nan.npy")
    assert dropped == 3 and np.array_equal(pts, np.delete(cloud, [3, 7, 9], axis=0))
    with pytest.raises(PointFileError) as err:
        load_points(tmp_path / "nan.npy", NonFinite.REFUSE)
    assert err.value.field == "points[3]"


def test_empty_clouds_refused(tmp_path: Path):
    np.save(tmp_path / "empty.npy", np.zeros((0, 3)))
    with pytest.raises(PointFileError, match="empty cloud"):
        load_points(tmp_path / "empty.npy")
    with pytest.raises(PointFileError, match="all 2 points are non-finite"):
        finite_points(np.full((2, 3), np.nan))
    with pytest.raises(PointFileError, match="empty cloud"):
        Sensor.from_points(np.zeros((0, 3)))


def test_scene_file_point_obstacle_reads_pcd(tmp_path: Path, cloud: np.ndarray):
    data = np.hstack([cloud * 0.1 + [1.0, 1.0, 1.0]]).astype("<f4").tobytes()
    (tmp_path / "c.pcd").write_bytes(_pcd_header(50, "binary") + data)
    scene = vofabrik.scene.scene_from_dict(
        {"goals": [[1, 0, 0]], "obstacles": [{"type": "points", "file": "c.pcd"}]},
        "s.yaml",
        tmp_path,
    )
    assert len(scene.obstacles[0].points) == 50


# ---- the voxel cover -----------------------------------------------------------------------------


@pytest.mark.parametrize("voxel", [0.01, 0.05, 0.3])
def test_voxel_cover_holds_every_point(rng, voxel: float):
    pts = np.concatenate(
        [
            rng.uniform(-1.5, 1.5, (10_000, 3)),
            np.round(rng.uniform(-1, 1, (500, 3)) / voxel) * voxel,  # on voxel faces and corners
        ]
    )
    radius = 0.01
    centres, radii = voxel_spheres(pts, radius, voxel)
    # every point's ball lies in some sphere: distance to the nearest centre + radius <= its radius
    key = np.floor(pts / voxel)
    idx = {tuple(k): i for i, k in enumerate(np.floor(centres / voxel))}
    own = np.array([idx[tuple(k)] for k in key])
    d = np.linalg.norm(pts - centres[own], axis=1) + radius
    assert np.all(d <= radii[own])
    # and the voxels are exactly the occupied ones, sorted, each once
    assert np.array_equal(occupied_voxels(pts, voxel), np.unique(key.astype(np.int64), axis=0))
    assert len(centres) == len(np.unique(key, axis=0))
    # the compiled centres are numpy's (index + 0.5) * voxel, bit for bit
    assert np.array_equal(centres, (np.unique(key.astype(np.int64), axis=0) + 0.5) * voxel)


@pytest.mark.parametrize("voxel", [0.05, 1 / 3, 0.07, 2.5e-3])
@pytest.mark.parametrize("far", [0, 37_000])
def test_voxel_indices_are_the_divisions_even_next_to_faces(rng, voxel: float, far: int):
    # the kernel multiplies by 1 / voxel unless a product is too near an integer; coordinates a
    # few ulps either side of voxel faces, among them some whose product and quotient have
    # different floors, and clouds with none near a face (the multiplied path alone)
    near = np.arange(far - 20, far + 20) * voxel  # a box of voxels small enough to mark
    near = (near[:, None] + np.arange(-3, 4)[None, :] * np.spacing(near)[:, None]).ravel()
    split = near[np.floor(near * (1.0 / voxel)) != np.floor(near / voxel)]
    assert len(split) > 0
    faces = rng.choice(np.concatenate([near, split]), (3000, 3))
    inside = rng.uniform(far - 20, far + 20, (2000, 3)) * voxel
    for pts in (faces, inside, np.concatenate([inside, split[:1, None].repeat(3, 1)])):
        ref = np.unique(np.floor(pts / voxel).astype(np.int64), axis=0)
        assert np.array_equal(occupied_voxels(pts, voxel), ref)
        assert np.array_equal(voxel_spheres(pts, 0.0, voxel)[0], (ref + 0.5) * voxel)


def test_voxel_cover_far_spread_falls_back(rng):
    pts = rng.normal(0.0, 1e9, (100, 3))
    assert np.array_equal(
        occupied_voxels(pts, 1e-3), np.unique(np.floor(pts / 1e-3).astype(np.int64), axis=0)
    )


# ---- planning against changing frames ------------------------------------------------------------


#: A ball of 40 points, radius 2 cm (seeded), that drops from 0.3 m above the tip's straight path
#: at 0.5 m/s onto it (from the side the planner can pass), arriving at t = 0.6 s.
def _ball(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    return u / np.linalg.norm(u, axis=1)[:, None] * rng.uniform(0, 1, (n, 1)) ** (1 / 3)


BLOB = 0.02 * _ball(40, 7)
#: Halfway along the Float Arm tip's straight path to the goal, 4 cm to its side.
LANDING = np.array([2.625, 0.3, 0.0]) - 0.04 * np.array([0.8, 0.6, 0.0])


def dropping_blob(t: float) -> np.ndarray:
    """The sensed points at time ``t`` [s], ``(40, 3)`` [m]."""
    return BLOB + LANDING + [0.0, 0.0, max(0.0, 0.3 - 0.5 * t)]


def free_scene() -> Scene:
    return Scene(vofabrik.robots.float_arm(), np.zeros(19), [[2.4, 0.6, 0.0]], (), max_steps=150)


def blob_sensor() -> Sensor:
    return Sensor.from_callable(dropping_blob, 10.0, voxel=0.02)


@pytest.fixture(scope="module")
def sensed_run():
    scene, sensor = free_scene(), blob_sensor()
    return scene, sensor, vofabrik.plan(scene, sensor=sensor)


def test_plan_avoids_a_cloud_that_moves_onto_the_path(sensed_run):
    scene, sensor, traj = sensed_run
    assert traj.all_reached
    rec = traj.meta["sensor"]
    # a 0.2 s step at 10 Hz: each step uses the frame taken at its start, every second frame
    assert rec["step_frames"][:4] == [0, 2, 4, 6]
    assert len(rec["step_frames"]) == len(traj.steps)
    report = vofabrik.check(scene, traj, sensor=sensor)
    assert report.ok, report.summary()
    assert report.min_obstacle_clearance < 0.2  # the blob came near: the check measured it


def test_ignoring_the_updates_would_collide(sensed_run):
    from vofabrik.safety.fcl import ViolationKind

    scene, sensor, _ = sensed_run
    blind = vofabrik.plan(scene, sensor=Sensor.from_points(dropping_blob(0.0), voxel=0.02))
    report = vofabrik.check(scene, blind, sensor=sensor)
    kinds = {v.kind for v in report.violations}
    assert ViolationKind.COLLISION in kinds  # the straight path runs through the landed blob
    assert ViolationKind.SENSOR in kinds  # and the record shows the frames it did not use


def test_the_fallback_gets_round_a_sensed_ball_that_stalls_the_local_planner():
    """The same ball landing 0.3 of the way along the path, 4 cm to the other side: VO-FABRIK's
    local steps stall in front of it; the global fallback's tip path, planned through the
    spheres of the frame in effect (the sensed ones), takes the tip round, checked against every
    frame. The default solver gets round it with local steps."""
    tip, goal = np.array([2.85, 0.0, 0.0]), np.array([2.4, 0.6, 0.0])
    spot = tip + 0.3 * (goal - tip) + 0.04 * np.array([0.8, 0.6, 0.0])

    def ball(t: float) -> np.ndarray:
        return BLOB + spot + [0.0, 0.0, max(0.0, 0.3 - 0.5 * t)]

    scene = free_scene()
    alone = Sensor.from_callable(ball, 10.0, voxel=0.02)
    local = vofabrik.plan(scene, sensor=alone, solver="vo-fabrik")
    assert local.goals[0].status is GoalStatus.BLOCKED
    default = vofabrik.plan(scene, sensor=Sensor.from_callable(ball, 10.0, voxel=0.02))
    assert default.goals[0].status is GoalStatus.REACHED
    assert vofabrik.check(scene, default, sensor=alone).ok
    sensor = Sensor.from_callable(ball, 10.0, voxel=0.02)
    traj = vofabrik.plan(scene, sensor=sensor, fallback=True, solver="vo-fabrik")
    g = traj.goals[0]
    assert g.status is GoalStatus.REACHED and g.method is GoalMethod.FALLBACK
    assert [p["status"] for p in traj.meta["fallback"]["tip_paths"]] == ["found"]
    report = vofabrik.check(scene, traj, sensor=sensor)
    assert report.ok, report.summary()
    assert report.min_obstacle_clearance >= scene.margin


def test_plan_is_deterministic(sensed_run):
    scene, _, traj = sensed_run
    again = vofabrik.plan(scene, sensor=blob_sensor())
    assert np.array_equal(traj.positions, again.positions)
    assert again.meta["sensor"]["frames"] == traj.meta["sensor"]["frames"]


def test_check_refuses_other_frames(sensed_run):
    from vofabrik.errors import VofabrikError
    from vofabrik.safety.fcl import ViolationKind

    scene, _, traj = sensed_run
    moved = Sensor.from_callable(
        lambda t: dropping_blob(t) + np.array([0.0, 0.0, 1e-6]), 10.0, voxel=0.02
    )
    report = vofabrik.check(scene, traj, sensor=moved)
    assert not report.ok
    assert all(v.kind is ViolationKind.SENSOR for v in report.violations)
    with pytest.raises(VofabrikError, match="sensed frames"):
        vofabrik.check(scene, traj)  # no sensor given: cannot check


def test_start_in_collision_with_the_first_frame(sensed_run):
    scene = free_scene()
    on_arm = Sensor.from_points([[1.0, 0.0, 0.0]])
    with pytest.raises(vofabrik.InvalidInputError, match="sensed cloud"):
        vofabrik.plan(scene, sensor=on_arm)


def test_frame_in_effect():
    s = Sensor.from_frames([(0.0, [[5, 5, 5]]), (0.25, [[5, 5, 6]]), (1.0, [[5, 6, 6]])])
    assert [s.index_at(t) for t in (0.0, 0.2, 0.25, 0.2 + 0.05, 0.99, 1.0, 7.0)] == [
        0,
        0,
        1,
        1,
        1,
        2,
        2,
    ]
    c = Sensor.from_callable(lambda t: [[5.0, 5.0, t]], 30.0)
    assert c.index_at(0.2 + 0.2 + 0.2) == 18  # 0.6000000000000001 s
    assert c.frame(18).cloud.points[0, 2] == 18 / 30.0
    with pytest.raises(vofabrik.InvalidInputError, match="increase"):
        Sensor.from_frames([(0.0, [[1, 1, 1]]), (0.0, [[1, 1, 1]])])
    with pytest.raises(vofabrik.InvalidInputError, match="at or before 0"):
        Sensor.from_frames([(0.5, [[1, 1, 1]])])
    with pytest.raises(vofabrik.InvalidInputError, match="rate"):
        Sensor.from_callable(lambda t: [[1, 1, 1]], 0.0)


def test_scene_file_sensor(tmp_path: Path):
    times = [0.0, 0.1, 0.2]
    names = []
    for k, t in enumerate(times):
        np.save(tmp_path / f"f{k}.npy", np.vstack([dropping_blob(t), [np.nan, 0.0, 0.0]]))
        names.append(f"f{k}.npy")
    data = {
        "robot": "float_arm",
        "goals": [[2.4, 0.6, 0.0]],
        "max_steps": 3,
        "sensor": {"frames": names, "rate": 10, "voxel": 0.02},
    }
    scene = vofabrik.scene.scene_from_dict(data, "s.yaml", tmp_path)
    assert scene.sensor is not None and scene.sensor.index_at(0.2) == 2
    traj = vofabrik.plan(scene)
    assert traj.meta["sensor"]["step_frames"] == [0, 2, 2]
    assert [f["dropped"] for f in traj.meta["sensor"]["frames"]] == [1, 1]
    bad = dict(data, sensor={"frames": names})
    with pytest.raises(vofabrik.SceneFileError, match="sensor.rate"):
        vofabrik.scene.scene_from_dict(bad, "s.yaml", tmp_path)
    bad = dict(data, sensor={"frames": [{"time": 0.0, "file": "nope.npy"}]})
    with pytest.raises(vofabrik.SceneFileError, match=r"sensor.frames\[0\].file"):
        vofabrik.scene.scene_from_dict(bad, "s.yaml", tmp_path)


def _scene_with_a_moving_sphere() -> Scene:
    scene = vofabrik.load_scene("cavity-extended")
    return Scene(
        scene.robot,
        scene.start,
        scene.goals,
        (*scene.obstacles, vofabrik.Sphere([2.0, 0.3, 0.3], 0.05, [0.0, -0.1, 0.0])),
    )


def _frame_points(rng) -> np.ndarray:
    """A falling blob and a scatter of points reaching beyond the scene's box (so the frame's
    grid is larger than the scene's)."""
    return np.concatenate(
        [dropping_blob(0.0), rng.uniform([0.5, -1.2, -0.8], [3.6, 1.2, 0.9], (3000, 3))]
    )


def _frame_spheres(rng, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_frame_points` covered at ``voxel``."""
    return voxel_spheres(_frame_points(rng), 0.0, voxel)


def _static_scene() -> Scene:
    return vofabrik.load_scene("cavity-extended")


def _assert_same_arrays(fast, full) -> None:
    from vofabrik.planning.arrays import Arrays

    for f in fields(Arrays):
        if f.name != "cm":
            a, b = getattr(fast, f.name), getattr(full, f.name)
            assert np.array_equal(a, b) and np.asarray(a).dtype == np.asarray(b).dtype, f.name


def test_sensed_arrays_match_a_full_rebuild(rng):
    """The planner's fast update gives the same arrays as building them from scratch."""
    from vofabrik.planning.arrays import arrays, with_sensed

    scene = _scene_with_a_moving_sphere()
    base = arrays(scene)
    for c, r in (voxel_spheres(dropping_blob(0.0), 0.0, 0.02), _frame_spheres(rng, 0.05)):
        _assert_same_arrays(with_sensed(scene, base, c, r), arrays(scene, (c, r)))


@pytest.mark.parametrize("moving", [False, True])
def test_a_frame_s_arrays_from_its_points_match_a_full_rebuild(rng, moving: bool):
    """The update from a frame's points (one compiled call for a scene without moving spheres,
    the general path otherwise or when the frame's voxel box is too large to mark) gives the
    arrays built from scratch from the frame's voxel spheres."""
    from vofabrik.geometry import frame
    from vofabrik.planning.arrays import arrays, with_cloud
    from vofabrik.planning.settings import GRID_CELL
    from vofabrik.scene.obstacles import PointCloud

    scene = _scene_with_a_moving_sphere() if moving else _static_scene()
    base = arrays(scene)
    inside = rng.uniform([1.6, -0.4, -0.4], [2.9, 0.4, 0.4], (2000, 3))  # within the scene's box
    spread = rng.normal(0.0, 300.0, (500, 3))  # a box of voxels too large to mark
    clouds = [
        PointCloud(dropping_blob(0.0), 0.0, 0.02),
        PointCloud(_frame_points(rng), 0.0, 0.05),
        PointCloud(inside, 0.01, 0.05),
        PointCloud(inside[:1], 0.0, 0.05),
        PointCloud(spread, 0.0, 0.05),
    ]
    for cloud in clouds:
        full = arrays(scene, cloud.spheres())
        _assert_same_arrays(with_cloud(scene, base, cloud), full)
        r = full.radii[-1]
        ok = frame.with_frame(
            cloud.points, cloud.voxel, r, base.centers, base.radii, base.static_centers,
            base.static, GRID_CELL,
        )[0]  # fmt: skip
        assert ok == (cloud is not clouds[-1])


def test_sensed_near_spheres_match_brute_force(rng):
    """With a frame's spheres added by the fast update, the grid query finds exactly the spheres
    the brute-force query does (the scene's, moving and static, and the frame's)."""
    from vofabrik.planning.arrays import with_cloud
    from vofabrik.planning.run import Run
    from vofabrik.planning.settings import RESOLUTION
    from vofabrik.safety import configuration as safety
    from vofabrik.scene.obstacles import PointCloud

    found = 0
    for k, voxel, scene in ((1, 0.05, _scene_with_a_moving_sphere()), (2, 0.02, _static_scene())):
        run = Run(scene, RESOLUTION)
        arm, caps = scene.robot, scene.robot.capsules
        cloud = PointCloud(_frame_points(np.random.default_rng(k)), 0.0, voxel)
        run.arr = with_cloud(scene, run.scene_arr, cloud)
        a = run.arr
        m = len(run.scene_arr.radii)
        for _ in range(60):
            q = rng.uniform(arm.lower, arm.upper) * rng.uniform(0.0, 1.0)
            t = float(rng.uniform(0.0, 2.0))
            d = float(rng.uniform(0.0, 0.5))
            want = safety.near_spheres(
                arm.origins, arm.axes, caps.frame, caps.a, caps.b, caps.radius, q,
                a.centers, a.radii, a.velocities, t, scene.time_step, d,
            )  # fmt: skip
            got = run.near(q, t, d)
            assert np.array_equal(got, want)
            found += int(np.count_nonzero(got >= m))
    assert found > 100  # the frames' spheres are found, not only the scene's


def test_grid_pair_is_the_grid_of_the_concatenation(rng):
    """``grid.build_pair`` gives ``grid.build`` over both sets, items mapped, bit for bit."""
    from vofabrik.geometry import grid

    for m, k in ((0, 5), (40, 0), (300, 700), (1, 1)):
        first = rng.uniform(-1.0, 1.0, (m, 3))
        second = rng.uniform(-0.5, 2.0, (k, 3))
        index = np.sort(rng.choice(2 * m + 1, m, replace=False)).astype(np.int64)
        offset = 2 * m + 3
        geo, start, items, cell = grid.build_pair(first, index, second, offset, 0.15)
        g2, s2, i2, c2 = grid.build(np.concatenate([first, second]), 0.15)
        names = np.concatenate([index, offset + np.arange(k)])
        assert np.array_equal(geo, g2) and np.array_equal(start, s2) and cell == c2
        assert np.array_equal(items, names[i2])


def test_benchmark_smoke(tmp_path: Path):
    """benchmarks/sensed.py --smoke runs and reports (no timing assertions)."""
    import json
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import sensed  # type: ignore[import-not-found]

    out = tmp_path / "sensed.json"
    assert sensed.main(["--smoke", "--json", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    assert [c["name"] for c in data["cases"]] == ["camera", "cloud only"]
    for case in data["cases"]:
        assert case["points_per_frame"] == 10_000
        assert case["update_ms"]["n"] == case["step_ms"]["n"] >= 1
    assert data["cases"][0]["scene_spheres"] > 0 == data["cases"][1]["scene_spheres"]


def test_default_planner_reaches_through_a_noisy_cloud_only_cavity():
    """With only a fresh noisy cloud each step (no modelled wall), the default planner keeps a
    berth that the next frame's cover does not cross, and reaches the first goal."""
    import sys
    from dataclasses import replace

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import sensed  # type: ignore[import-not-found]

    scene = vofabrik.load_scene("cavity-extended")
    scene = replace(scene, obstacles=(), goals=scene.goals[:1])
    fused, _ = sensed.cloud_only_frames(int(sensed.RATE * scene.time_step * scene.max_steps) + 1)
    sensor = Sensor.from_frames(fused, voxel=sensed.VOXEL)
    tr = vofabrik.plan(scene, sensor=sensor)
    assert tr.goals[0].status is GoalStatus.REACHED, tr.goals[0].reason
    report = vofabrik.check(scene, tr, sensor=sensor)
    assert report.ok, report.summary()


def test_check_of_a_start_only_trajectory_uses_the_first_frame():
    from vofabrik.safety.fcl import ViolationKind

    scene = free_scene()
    traj = vofabrik.plan(scene, sensor=blob_sensor())
    start_only = vofabrik.Trajectory(
        traj.joint_names, traj.positions[:1], traj.times[:1], meta=traj.meta
    )
    near_tip = Sensor.from_points([[2.92, 0.0, 0.0]])  # 7 cm past the tip: clear, but near
    report = vofabrik.check(scene, start_only, sensor=near_tip)
    assert report.min_obstacle_clearance < 0.2
    assert {v.kind for v in report.violations} <= {ViolationKind.SENSOR, ViolationKind.GOAL}


def test_cli_plan_and_check_a_sensed_scene_file(tmp_path: Path, capsys):
    """`vofabrik plan` and `vofabrik check` take the frames from the scene file; the record
    survives the trajectory file."""
    import yaml

    from vofabrik.cli import main

    names = []
    for k in range(8):  # the dropping ball at 10 Hz over the first 0.7 s, then it stays
        np.save(tmp_path / f"f{k}.npy", dropping_blob(k / 10.0))
        names.append(f"f{k}.npy")
    scene = {
        "robot": "float_arm",
        "goals": [[2.4, 0.6, 0.0]],
        "max_steps": 150,
        "sensor": {"frames": names, "rate": 10, "voxel": 0.02},
    }
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(scene))
    out = tmp_path / "t.json"
    assert main(["plan", str(tmp_path / "s.yaml"), "-o", str(out)]) == 0
    traj = vofabrik.Trajectory.from_json(out)
    assert traj.meta["sensor"]["step_frames"][:5] == [0, 2, 4, 6, 7]
    assert main(["check", str(tmp_path / "s.yaml"), str(out)]) == 0
    assert "PASS" in capsys.readouterr().out


def test_oriented_goals_poll_the_sensor_too(tmp_path: Path):
    """Steps towards a goal with a tip direction use the frame in effect as well."""
    from vofabrik.safety.fcl import ViolationKind

    data = {
        "robot": "float_arm",
        "goals": [
            {"position": [2.7, 0.3, 0.0], "direction": [0.0, 1.0, 0.0], "angle_tolerance": 1}
        ],
        "max_steps": 6,
    }
    scene = vofabrik.scene.scene_from_dict(data)
    assert scene.orientations
    traj = vofabrik.plan(scene, sensor=blob_sensor())
    rec = traj.meta["sensor"]
    assert len(traj.steps) >= 3 and rec["step_frames"] == [2 * k for k in range(len(traj.steps))]
    report = vofabrik.check(scene, traj, sensor=blob_sensor())
    assert {v.kind for v in report.violations} <= {ViolationKind.GOAL}


def test_interrupted_run_keeps_a_checkable_record():
    from vofabrik.safety.fcl import ViolationKind

    seen = []

    def stop(rec) -> None:
        seen.append(rec)
        if len(seen) == 3:
            raise KeyboardInterrupt

    scene = free_scene()
    traj = vofabrik.plan(scene, sensor=blob_sensor(), on_step=stop)
    assert traj.partial and len(traj.steps) == 3
    assert traj.meta["sensor"]["step_frames"] == [0, 2, 4]
    report = vofabrik.check(scene, traj, sensor=blob_sensor())
    assert {v.kind for v in report.violations} <= {ViolationKind.GOAL}

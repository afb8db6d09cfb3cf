"""Animations: the frames follow the trajectory; GIF and MP4 files; the progress bar."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("tqdm")

from PIL import Image, ImageSequence

from viz_helpers import arm_pixels, mixed_scene, sweep
from vofabrik.errors import InvalidInputError
from vofabrik.viz import animate

SIZE = (320, 240)


@pytest.fixture(scope="module")
def scene():
    return mixed_scene()


@pytest.fixture(scope="module")
def traj(scene):
    return sweep(scene, rows=8)


def test_frame_rows_keep_the_last_row(traj):
    assert animate.frame_rows(traj) == list(range(8))
    assert animate.frame_rows(traj, stride=3) == [0, 3, 6, 7]
    rows = animate.frame_rows(traj, max_frames=3)
    assert rows[0] == 0 and rows[-1] == 7 and len(rows) == 3
    with pytest.raises(InvalidInputError, match="stride"):
        animate.frame_rows(traj, stride=0)


def test_gif_has_one_frame_per_row_and_the_arm_moves(tmp_path, scene, traj, capsys):
    out = animate.animate(scene, traj, tmp_path / "a.gif", fps=5, size=SIZE, steps=False)
    assert out.rows == tuple(range(8)) and out.size == SIZE
    frames = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(Image.open(out.path))]
    assert len(frames) == 8
    assert all(f.shape == (240, 320, 3) for f in frames)
    masks = [arm_pixels(f) for f in frames]
    assert all(m.sum() > 100 for m in masks)  # the arm is in every frame
    centroids = [np.argwhere(m).mean(axis=0) for m in masks]
    # the arm sweeps: it is drawn somewhere else at the end than at the start
    assert np.linalg.norm(centroids[-1] - centroids[0]) > 5
    assert Image.open(out.path).info["duration"] == 200
    err = capsys.readouterr().err
    assert "rendering frames" in err and "8/8" in err


def test_frames_match_a_fresh_drawing_of_the_row(scene, traj):
    r = animate.FrameRenderer(scene, traj, size=SIZE, steps=True)
    moved = r.draw(5)
    fresh = animate.FrameRenderer(scene, traj, size=SIZE, steps=True)
    fresh.draw(0)
    again = fresh.draw(5)
    assert np.array_equal(moved, again)  # moving the artists equals drawing that row afresh
    assert not np.array_equal(moved, fresh.draw(0))


def test_a_frame_is_the_whole_drawing_but_where_the_arm_crosses_a_face(scene, traj):
    """A frame is the background drawn once with the moving artists drawn over it: the same
    pixels as drawing the whole figure, except where a translucent face that the whole
    drawing puts in front of the arm now lies under it."""
    r = animate.FrameRenderer(scene, traj, size=(640, 320), steps=True)
    frame = r.draw(5)
    r.canvas.draw()  # the whole figure, the usual way
    whole = np.asarray(r.canvas.buffer_rgba())[:, :, :3]
    differ = np.any(frame != whole, axis=2)
    x0 = int(min(a.get_tightbbox().x0 for a in r.step_axes))
    assert x0 > r.ax.bbox.x1
    assert not differ[:, x0:].any()  # the per-step plots, their cursors and legend
    assert 0 < differ.sum() < 0.01 * differ.size


def test_gif_frames_keep_the_colours_of_the_drawing(tmp_path, scene, traj):
    out = animate.animate(scene, traj, tmp_path / "a.gif", size=(640, 320), progress=False)
    gif = [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(Image.open(out.path))]
    r = animate.FrameRenderer(scene, traj, size=(640, 320), steps=True)
    for row in (0, 4, 7):
        drawn = r.draw(row).astype(int)
        shown = gif[row].astype(int)
        assert np.abs(drawn - shown).mean() < 0.5  # of 255
        # each colour that covers 20 pixels or more in the drawing (the thin lines' own
        # colours among them) is in the GIF's frame, within 30 levels over R, G and B
        colours, counts = np.unique(drawn.reshape(-1, 3), axis=0, return_counts=True)
        palette = np.unique(shown.reshape(-1, 3), axis=0)
        for c in colours[counts >= 20]:
            assert np.abs(palette - c).sum(axis=1).min() <= 30, c


def test_mp4_is_written(tmp_path, scene, traj):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = animate.animate(
        scene, traj, tmp_path / "a.mp4", fps=10, size=SIZE, stride=2, progress=False
    )
    reader = imageio_ffmpeg.read_frames(str(out.path))
    meta = next(reader)
    frames = list(reader)
    assert tuple(meta["size"]) == SIZE
    assert len(frames) == len(out.rows) == 5


def test_bad_output_suffix_is_refused_before_drawing(tmp_path, scene, traj):
    with pytest.raises(InvalidInputError, match="suffix"):
        animate.animate(scene, traj, tmp_path / "a.avi")
    with pytest.raises(InvalidInputError, match="fps"):
        animate.animate(scene, traj, tmp_path / "a.gif", fps=0)
    assert list(tmp_path.iterdir()) == []

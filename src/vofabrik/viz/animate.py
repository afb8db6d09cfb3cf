"""Animation of a trajectory: frames drawn with matplotlib, written as GIF (Pillow) or MP4
(the ffmpeg that the ``imageio-ffmpeg`` wheel ships), with a progress bar (tqdm) on stderr."""

from __future__ import annotations

import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from vofabrik.errors import InvalidInputError
from vofabrik.scene.scene import Scene
from vofabrik.trajectory import Trajectory
from vofabrik.viz import figures, shapes

FORMATS = (".gif", ".mp4")


@dataclass(frozen=True)
class Animation:
    """What :func:`animate` wrote.

    Attributes:
        path: The file.
        rows: The trajectory rows shown, one per frame.
        size: Frame size in pixels ``(width, height)``.
        fps: Frames per second.
    """

    path: Path
    rows: tuple[int, ...]
    size: tuple[int, int]
    fps: float


class FrameRenderer:
    """Draws the scene once, then moves the arm, the moving obstacles, the tip path and the
    per-step cursors to any trajectory row.

    Everything that does not move (axes, ticks and their labels, panes, static obstacles, goals,
    the per-step plots) is drawn once into a background image; a frame is that image with the
    moving artists drawn over it, about a tenth of a whole drawing's work. So the arm is drawn
    over the static obstacles, also where a whole drawing's depth order would put a translucent
    obstacle's face in front of it.

    Args:
        scene, trajectory: What to show.
        steps: Also show the per-step plots beside the 3D view, with a cursor at the row.
        size: Frame size in pixels ``(width, height)``; multiples of 16 suit MP4 encoders.
        dpi: Resolution (points to pixels).
    """

    def __init__(
        self,
        scene: Scene,
        trajectory: Trajectory,
        *,
        steps: bool = True,
        size: tuple[int, int] = (960, 480),
        dpi: float = 80.0,
    ) -> None:
        self.scene = scene
        self.trajectory = trajectory
        w, h = size
        self.figure = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.figure)
        bounds = shapes.scene_bounds(scene, trajectory)
        if steps and trajectory.steps:
            grid = self.figure.add_gridspec(
                3, 2, width_ratios=(1.45, 1.0), left=0.0, right=0.97, wspace=0.25, hspace=0.35
            )
            self.ax = figures.axes_3d(self.figure, grid[:, 0])
            self.step_axes = [self.figure.add_subplot(grid[i, 1]) for i in range(3)]
            for a in self.step_axes[1:]:
                a.sharex(self.step_axes[0])
            figures.draw_steps(self.step_axes, trajectory, margin=scene.margin, step=0, scene=scene)
        else:
            self.ax = figures.axes_3d(self.figure)
            self.step_axes = []
        self.ax.view_init(elev=figures.ELEV, azim=figures.AZIM)
        self.artists = figures.draw_scene(self.ax, scene, trajectory, 0, bounds=bounds, zoom=1.25)
        self.cursors = [
            a for a in figures.find(self.figure, "") if (a.get_gid() or "").endswith(":cursor")
        ]
        self.tip = shapes.tip_path(scene.robot, trajectory.positions)
        self.shapes = shapes.scene_shapes(scene)
        # placed once where the axes place it when they draw it (a frame draws it alone); a
        # given y turns their placing off, and the 3D axes scale a given y by 0.92
        self.title = self.ax.set_title("", fontsize=9, y=1.0)
        self.title.set_y(1.0)
        drawn = self.artists
        moving_obstacles = [
            art
            for shape, art in zip(self.shapes, drawn.obstacles)
            if shape.moving and len(shape.faces)
        ]
        #: drawn anew in each frame, in this order, over the background
        self.moving: list[Any] = [*moving_obstacles, *drawn.links]
        self.moving += [x for x in (drawn.joints, drawn.tip_path) if x is not None]
        for cursor in self.cursors:
            self.moving += _from(cursor)
        self.moving.append(self.title)
        self._background: Any = None

    def draw(self, row: int) -> np.ndarray:
        """Render row ``row``; returns the frame as RGB ``(height, width, 3)`` uint8."""
        tr = self.trajectory
        s = figures.resolve_step(tr, row)
        pose = shapes.arm_pose(self.scene.robot, tr.positions[s])
        for i, line in enumerate(self.artists.links):
            line.set_data_3d(  # type: ignore[attr-defined]
                [pose.a[i, 0], pose.b[i, 0]],
                [pose.a[i, 1], pose.b[i, 1]],
                [pose.a[i, 2], pose.b[i, 2]],
            )
        if self.artists.joints is not None:
            p = pose.points
            self.artists.joints._offsets3d = (p[:, 0], p[:, 1], p[:, 2])  # type: ignore[attr-defined]
        if self.artists.tip_path is not None:
            t = self.tip[: s + 1]
            self.artists.tip_path.set_data_3d(t[:, 0], t[:, 1], t[:, 2])  # type: ignore[attr-defined]
        time = float(tr.times[s])
        for shape, art in zip(self.shapes, self.artists.obstacles):
            if shape.moving and len(shape.faces):
                art.set_verts(shape.at(time)[shape.faces])  # type: ignore[attr-defined]
        for c in self.cursors:
            c.set_xdata([time, time])  # type: ignore[attr-defined]
        self.title.set_text(
            f"{self.scene.name}: t = {time:.1f} s, row {s} of {len(tr.times) - 1}"
            + (f", goal {tr.steps[s - 1].goal}" if s > 0 and len(tr.steps) >= s else "")
        )
        if self._background is None:
            self._background = self._draw_background()
        self.canvas.restore_region(self._background)
        for art in self.moving:
            if hasattr(art, "do_3d_projection"):  # what a 3D axes' draw does for its collections
                art.do_3d_projection()
            art.axes.draw_artist(art)
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.array(rgba[:, :, :3])

    def _draw_background(self) -> Any:
        """The whole figure drawn without the moving artists, as a region to restore."""
        for art in self.moving:
            art.set_visible(False)
        try:
            self.canvas.draw()
        finally:
            for art in self.moving:
                art.set_visible(True)
        return self.canvas.copy_from_bbox(self.figure.bbox)


def _from(artist: Any) -> list[Any]:
    """``artist`` and what its 2D axes draw after it (lines added later, the legend, the
    spines), in the axes' drawing order: drawn anew over it, they cover it as they do in a
    whole drawing."""
    ax = artist.axes
    order = sorted(
        (a for a in ax.get_children() if a is not ax.patch and a.get_visible()),
        key=attrgetter("zorder"),
    )
    return order[order.index(artist) :]


def frame_rows(trajectory: Trajectory, stride: int = 1, max_frames: int | None = None) -> list[int]:
    """Rows shown: every ``stride``-th, the last always included; thinned to ``max_frames``."""
    if stride < 1:
        raise InvalidInputError("stride", stride, "must be a positive integer")
    k = len(trajectory.positions)
    rows = list(range(0, k, stride))
    if rows[-1] != k - 1:
        rows.append(k - 1)
    if max_frames is not None and len(rows) > max_frames:
        if max_frames < 2:
            raise InvalidInputError("max_frames", max_frames, "must be at least 2")
        pick = np.unique(np.linspace(0, len(rows) - 1, max_frames).round().astype(int))
        rows = [rows[i] for i in pick]
    return rows


def _progress(total: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total, desc="rendering frames", unit="frame", disable=not enabled, file=sys.stderr
    )


def _frames(renderer: FrameRenderer, rows: Sequence[int], bar: Any) -> Iterator[np.ndarray]:
    for r in rows:
        frame = renderer.draw(r)
        bar.update(1)
        yield frame


def animate(
    scene: Scene,
    trajectory: Trajectory,
    path: str | Path,
    *,
    fps: float = 10.0,
    stride: int = 1,
    max_frames: int | None = None,
    steps: bool = True,
    size: tuple[int, int] = (960, 480),
    dpi: float = 80.0,
    progress: bool = True,
) -> Animation:
    """Write an animation of ``trajectory`` to ``path`` (``.gif`` or ``.mp4``).

    Args:
        scene, trajectory: What to show.
        path: Output file; its suffix picks the format.
        fps: Frames per second (the planning step is usually 0.2 s: 10 fps plays twice as fast).
        stride: Show every ``stride``-th trajectory row (the last one always).
        max_frames: Thin the rows evenly to at most this many frames.
        steps: Show the per-step plots beside the 3D view.
        size: Frame size in pixels ``(width, height)``.
        dpi: Resolution of the drawing.
        progress: Show a progress bar on stderr while the frames render.

    Raises:
        InvalidInputError: an unknown suffix, or a bad ``fps`` / ``stride`` / ``max_frames``.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise InvalidInputError("output", str(out), f"the suffix must be one of {FORMATS}")
    if not np.isfinite(fps) or fps <= 0:
        raise InvalidInputError("fps", fps, "must be a positive number")
    rows = frame_rows(trajectory, stride, max_frames)
    renderer = FrameRenderer(scene, trajectory, steps=steps, size=size, dpi=dpi)
    if out.parent and not out.parent.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
    with _progress(len(rows), progress) as bar:
        frames = _frames(renderer, rows, bar)
        if suffix == ".gif":
            # one palette for every frame, from the first, middle and last rows' frames
            samples = [renderer.draw(r) for r in (rows[0], rows[len(rows) // 2], rows[-1])]
            shape = _write_gif(out, frames, fps, np.concatenate(samples))
        else:
            shape = _write_mp4(out, frames, fps)
    return Animation(out, tuple(rows), shape, float(fps))


def _write_gif(
    path: Path, frames: Iterator[np.ndarray], fps: float, sample: np.ndarray
) -> tuple[int, int]:
    """The frames as a GIF in one palette, made from ``sample`` (RGB pixels): the scene's
    colours are the same in every frame."""
    palette = _Palette(sample)
    images = [palette.image(f) for f in frames]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=round(1000.0 / fps),
        loop=0,
        optimize=False,
    )
    return images[0].size


class _Palette:
    """256 colours (the most a GIF holds) chosen from sample pixels, and each frame's pixels
    mapped to the nearest of them.

    The mapping is exact (Pillow's own maps white to 252 grey, for one) and remembered per
    colour in a table of all 2^24, so a frame costs two lookups per pixel once its colours have
    been seen, far less than choosing a palette per frame."""

    def __init__(self, sample: np.ndarray) -> None:
        from PIL import Image

        # the most frequent colours exactly (the background, the lines' own colours), then
        # colours that cover the rest (the blends along edges, small marks); median cut, which
        # follows the pixel counts, would merge a thin line's colour into the greys
        colours, counts = np.unique(_packed(sample), return_counts=True)
        common = colours[np.argsort(-counts, kind="stable")[:EXACT_COLOURS]]
        blends = 256 - len(common)
        chosen = Image.fromarray(sample).quantize(colors=blends, method=Image.Quantize.MAXCOVERAGE)
        cut = np.array(chosen.getpalette() or [], dtype=np.int64).reshape(-1, 3)[:blends]
        self.rgb = np.concatenate([_unpacked(common), cut])
        self.flat = [int(v) for v in self.rgb.ravel()]
        self.index = np.zeros(1 << 24, dtype=np.uint8)  # colour -> palette entry, once known
        self.known = np.zeros(1 << 24, dtype=bool)

    def image(self, frame: np.ndarray) -> Any:
        from PIL import Image

        packed = _packed(frame)
        new = np.unique(packed[~self.known[packed]])
        if len(new):
            d = ((_unpacked(new)[:, None, :] - self.rgb[None, :, :]) ** 2).sum(axis=2)
            self.index[new] = np.argmin(d, axis=1)
            self.known[new] = True
        h, w = frame.shape[:2]
        im = Image.frombytes("P", (w, h), self.index[packed].tobytes())
        im.putpalette(self.flat)
        return im


#: Palette entries of :class:`_Palette` given to the sample's most frequent colours as they are.
EXACT_COLOURS = 128


def _packed(rgb: np.ndarray) -> np.ndarray:
    """RGB pixels ``(..., 3)`` uint8 as 24-bit integers, flat."""
    f = rgb.reshape(-1, 3).astype(np.uint32)
    return (f[:, 0] << 16) | (f[:, 1] << 8) | f[:, 2]


def _unpacked(packed: np.ndarray) -> np.ndarray:
    """24-bit colours back to RGB rows ``(k, 3)`` int64."""
    p = packed.astype(np.int64)
    return np.stack([(p >> 16) & 255, (p >> 8) & 255, p & 255], axis=1)


def _write_mp4(path: Path, frames: Iterator[np.ndarray], fps: float) -> tuple[int, int]:
    import imageio_ffmpeg

    first = next(frames)
    h, w = first.shape[:2]
    writer = imageio_ffmpeg.write_frames(
        str(path), (w, h), fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=2
    )
    writer.send(None)
    try:
        writer.send(np.ascontiguousarray(first))
        for f in frames:
            writer.send(np.ascontiguousarray(f))
    finally:
        writer.close()
    return (w, h)

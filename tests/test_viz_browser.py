"""The viewer as a person uses it: the page in headless Chromium, offline; scrub with the slider,
drag a goal with the mouse, press Re-plan.

Needs Debian's ``chromium`` (``apt-get install chromium``; ``.ci/run`` installs it) and the
``playwright`` package, which drives the system browser (no browser is downloaded). Without them
the test skips, unless ``VOFABRIK_REQUIRE_BROWSER=1`` (set by ``.ci/run`` once Chromium is
installed), when it fails instead.
"""

from __future__ import annotations

import io
import os
import shutil
import time

import numpy as np
import pytest

pytest.importorskip("viser")
pytest.importorskip("matplotlib")

from PIL import Image

from viz_helpers import arm_pixels, mixed_scene, sweep
from vofabrik.viz import viewer

REQUIRED = os.environ.get("VOFABRIK_REQUIRE_BROWSER") == "1"


def _chromium() -> str | None:
    for name in (os.environ.get("VOFABRIK_CHROMIUM"), "chromium", "chromium-browser"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def _missing(reason: str):
    if REQUIRED:
        pytest.fail(f"{reason} (VOFABRIK_REQUIRE_BROWSER=1)")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def browser():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright is not installed (pip install playwright)")
    exe = _chromium()
    if exe is None:
        _missing("no chromium executable: apt-get install chromium")
    with sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=exe,
            headless=True,
            args=["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
        )
        yield b
        b.close()


def _shot(page) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))


def _wait(cond, timeout: float = 30.0, every: float = 0.2) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(every)
    return bool(cond())


def _settled(read, still: float = 0.5, timeout: float = 15.0) -> np.ndarray:
    """``read()`` once it has returned the same value for ``still`` seconds (or at
    ``timeout``)."""
    end = time.monotonic() + timeout
    value, since = read(), time.monotonic()
    while time.monotonic() < end:
        time.sleep(0.1)
        now = read()
        if not np.array_equal(now, value):
            value, since = now, time.monotonic()
        elif time.monotonic() - since >= still:
            break
    return value


def _pixel(camera, point) -> np.ndarray:
    """Where ``point`` (world, [m]) appears on the page, from the camera viser reports: OpenCV
    convention (+z forward, +y down), vertical field of view, canvas filling the page."""
    w, x, y, z = np.asarray(camera.wxyz)
    rot = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    pc = rot.T @ (np.asarray(point) - np.asarray(camera.position))
    h, wd = camera.image_height, camera.image_width
    f = (h / 2) / np.tan(camera.fov / 2)
    return np.array([wd / 2 + f * pc[0] / pc[2], h / 2 + f * pc[1] / pc[2]])


def test_page_shows_the_arm_and_the_slider_scrubs_it(browser, tmp_path):
    scene = mixed_scene()
    traj = sweep(scene)
    replanned = []

    def planner(s):
        replanned.append(s)
        return sweep(s, rows=6)

    # plain lighting: the environment map takes ~10 s to prepare in software-rendered WebGL
    v = viewer.Viewer(scene, traj, port=0, planner=planner, light=True)
    page = browser.new_page(viewport={"width": 1100, "height": 700})
    outside: list[str] = []
    local = v.url.rstrip("/").replace("http://", "")

    def route(r):
        url = r.request.url
        if url.split("://", 1)[-1].startswith(local) or url.startswith(("data:", "blob:")):
            r.continue_()
        else:  # the page must not fetch anything from elsewhere
            outside.append(url)
            r.abort()

    page.route("**/*", route)
    try:
        page.goto(v.url)
        page.get_by_text("Timeline").wait_for(timeout=30_000)
        assert _wait(lambda: arm_pixels(_shot(page)).sum() > 400), "no arm on the page"
        first = _settled(lambda: _shot(page))  # the frame drawn, not one in progress
        Image.fromarray(first).save(tmp_path / "first.png")
        assert (first.min(axis=2) < 240).mean() > 0.05  # not a blank page
        page.get_by_text("0 of 11").wait_for(timeout=10_000)

        # scrub: focus the step slider and press End, as a keyboard user would
        slider = page.get_by_role("slider").first
        slider.focus()
        page.keyboard.press("End")
        assert _wait(lambda: v.row == 11), f"the server shows row {v.row}"
        page.get_by_text("11 of 11").wait_for(timeout=10_000)
        last = _settled(lambda: _shot(page))
        Image.fromarray(last).save(tmp_path / "last.png")
        assert np.abs(first.astype(int) - last.astype(int)).sum(axis=2).astype(bool).mean() > 0.005
        # the arm moved on screen (the panel on the right stays out of the comparison)
        view = slice(0, 680)
        a0, a1 = arm_pixels(first[:, view]), arm_pixels(last[:, view])
        assert a0.sum() > 400 and a1.sum() > 400
        shift = np.linalg.norm(np.argwhere(a0).mean(axis=0) - np.argwhere(a1).mean(axis=0))
        assert shift > 3, "the arm did not move on screen"

        # drag goal 0 by its x arrow with the mouse; find the arrow on screen from the camera
        # that the page reports to the server
        (client,) = v.server.get_clients().values()
        goal = v.goals[0]
        grab = _pixel(
            client.camera, goal + np.array([0.19, 0.0, 0.0])
        )  # on the arrow (scale 0.25 m)
        drop = _pixel(client.camera, goal + np.array([0.30, 0.0, 0.0]))
        page.mouse.move(*grab)
        page.mouse.down()
        for k in range(1, 11):
            page.mouse.move(*(grab + (drop - grab) * k / 10))
        page.mouse.up()
        assert _wait(lambda: v.goals[0][0] > goal[0] + 0.03), f"goal 0 is at {v.goals[0]}"
        page.get_by_text("goals 0 moved").wait_for(timeout=10_000)
        # the drag's last updates can reach the server after the first one past the mark (a
        # re-plan once took the goal 11 mm beyond the position read here): the goal counts as
        # moved once it has stayed put for half a second
        moved = _settled(lambda: np.array(v.goals[0], dtype=float))
        assert moved[0] > goal[0] + 0.03, f"goal 0 is at {moved}"
        np.testing.assert_allclose(moved[1:], goal[1:], atol=1e-6)  # along the arrow only

        # the Re-plan button plans the scene with the moved goal (here a stand-in planner)
        page.get_by_role("button", name="Re-plan").click()
        assert _wait(lambda: v.replans == 1)
        page.get_by_text("re-planned: 5 steps").wait_for(timeout=10_000)
        (planned,) = replanned
        np.testing.assert_allclose(planned.goals[0], moved)
        page.get_by_text("0 of 5").wait_for(timeout=10_000)
    finally:
        page.close()
        v.close()
    assert outside == []

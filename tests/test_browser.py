"""The exported replay page in a real browser: headless Chromium draws the robot.

How a time is chosen without a server or a script: ``export_html(at_time=t)``
writes a page whose robot is placed at t with the animation loaded paused, so
pages for t = 0 and t = T must differ where the arms moved. The playing page
(the default export) is also shot after a virtual-time budget longer than the
motion: meshcat clamps the finished animation at its last frame, so it must
look like the t = T page, not like the t = 0 one; that checks the animation's
key frames in the browser.

WebGL without a GPU: Chromium's software rasteriser SwiftShader, opted into
with ``--enable-unsafe-swiftshader --use-angle=swiftshader`` (Chromium's own
silent fallback to it is deprecated).

Skips only where no Chromium binary exists and ``CI`` is not set; in CI a
missing browser fails (install it with ``apt-get install -y chromium``).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from reactionless_pin.trajectory import Trajectory
from reactionless_pin.viz import replay, robot_for

from .test_viz import write_planar_file

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--hide-scrollbars",
    "--window-size=800,600",
]
#: Channel difference above which a pixel counts as changed (screenshots are 8-bit).
CHANGED = 0.1


def find_chromium() -> str | None:
    found = [shutil.which(name) for name in CANDIDATES]
    return next((p for p in found if p), None)


@pytest.fixture(scope="module")
def chromium() -> str:
    binary = find_chromium()
    if binary is None:
        if os.environ.get("CI"):
            pytest.fail(
                f"CI is set but no Chromium binary ({', '.join(CANDIDATES)}) is on PATH; "
                f"install it: apt-get install -y chromium"
            )
        pytest.skip(f"no Chromium binary ({', '.join(CANDIDATES)}) on PATH; install chromium")
    return binary


def screenshot(binary: str, page: Path, out: Path, budget_ms: int) -> np.ndarray:
    """RGB image (H, W, 3) in [0, 1] of ``page`` after ``budget_ms`` of virtual time."""
    profile = out.with_suffix(".profile")  # a fresh user-data-dir per run
    profile.mkdir()
    result = subprocess.run(
        [
            binary,
            *FLAGS,
            f"--user-data-dir={profile}",
            f"--screenshot={out}",
            f"--virtual-time-budget={budget_ms}",
            page.resolve().as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0 and out.is_file(), result.stderr[-2000:]
    return matplotlib.image.imread(out)[:, :, :3]


def changed(a: np.ndarray, b: np.ndarray) -> int:
    return int(np.count_nonzero(np.abs(a - b).max(axis=2) > CHANGED))


def gold_pixels(image: np.ndarray) -> int:
    """Pixels of the base's colour (gold, shaded): red and green well above blue."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return int(np.count_nonzero((r > 0.45) & (g > 0.3) & (g - b > 0.15) & (r - b > 0.3)))


def test_exported_page_draws_the_robot_and_its_motion(chromium, tmp_path):
    traj = Trajectory.load(write_planar_file(tmp_path / "planar.npz"))
    robot = robot_for(traj)
    pages = {}
    for name, at in (("start", 0.0), ("end", traj.duration), ("playing", None)):
        pages[name] = tmp_path / f"{name}.html"
        replay.export_html(robot, traj, pages[name], at_time=at)

    start = screenshot(chromium, pages["start"], tmp_path / "start.png", 3000)
    end = screenshot(chromium, pages["end"], tmp_path / "end.png", 3000)
    budget = int(1000 * (traj.duration + 3.0))  # the whole motion and page load
    playing = screenshot(chromium, pages["playing"], tmp_path / "playing.png", budget)

    assert start.shape == (600, 800, 3)
    assert start.std() > 0.05  # not a uniform page
    # The base (1.5 m gold box, ~100 x 100 px at this camera distance) is drawn.
    assert gold_pixels(start) > 2000 and gold_pixels(end) > 2000
    moved = changed(start, end)
    assert moved > 500, "the arms must be drawn elsewhere at the end than at the start"
    # After the animation has run it rests on its last frame: the end pose.
    assert changed(playing, end) < 0.1 * moved
    assert changed(playing, start) > 0.5 * moved

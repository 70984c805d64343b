"""The HTML viewer: one self-contained file, and in a real headless Chromium it draws the robot."""
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

import taichi_so
from taichi_so.logs import write_log
from taichi_so.scene import Scene
from taichi_so.viewer import page, write_html


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    sim = taichi_so.Simulation("twowheeled", envs=1, controller="ulr", seed=1)
    series = sim.run(steps=60, record=("base", "joints", "sensors", "motors", "controller"))
    path = str(tmp_path_factory.mktemp("viewer") / "run.npz")
    write_log(path, sim, series)
    return path


def test_self_contained(log):
    out = write_html(log)
    assert out == log[:-4] + ".html"
    assert sorted(os.listdir(os.path.dirname(log))) == ["run.html", "run.npz"]   # no .tmp left
    text = open(out, encoding="utf-8").read()
    for ref in ("http://", "https://", "src="):
        assert ref not in text
    assert '"body":"twowheeled"' in text and "<canvas" in text


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    pytest.skip("no Chromium: apt-get install chromium (Debian's package)")


def screenshot(browser, html, tmp_path):
    png = str(tmp_path / (os.path.basename(html) + ".png"))
    subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                    "--window-size=800,600", "--virtual-time-budget=3000", f"--user-data-dir={tmp_path / 'profile'}",
                    f"--screenshot={png}", "file://" + os.path.abspath(html)],
                   check=True, timeout=60, capture_output=True)
    from PIL import Image
    return np.asarray(Image.open(png).convert("RGB"), float) / 255.0


def shape_pixels(img, colors):
    """Mask of the pixels close to colour * s, s in [0.3, 1.1], for one of `colors`."""
    mask = np.zeros(img.shape[:2], bool)
    for c in np.asarray(colors, float):
        s = np.clip(img @ c / (c @ c), 0.3, 1.1)
        mask |= np.linalg.norm(img - s[..., None] * c, axis=-1) < 0.05
    return mask


def test_draws_robot_in_chromium(log, tmp_path):
    browser = chromium()
    out = write_html(log, str(tmp_path / "robot.html"))
    data = Scene(log).describe()
    colors = data["color"]
    mask = shape_pixels(screenshot(browser, out, tmp_path), colors)
    assert mask.sum() > 200, mask.sum()
    ys, xs = np.nonzero(mask)                                 # the robot sits in the middle of the view
    assert 200 < xs.mean() < 600 and 150 < ys.mean() < 450, (xs.mean(), ys.mean())
    # the negative control: the same page and scene without its shapes draws none of those pixels
    data.update(kinds=[], color=[])
    for e in data["envs"]:
        e.update(radius=[], a=[[] for _ in e["a"]], b=[[] for _ in e["b"]], rot=[[] for _ in e["rot"]])
    empty = tmp_path / "empty.html"
    empty.write_text(page({**data, "fps": 30.0}), encoding="utf-8")
    assert re.search(r'"kinds":\[\]', empty.read_text())
    assert shape_pixels(screenshot(browser, str(empty), tmp_path), colors).sum() < 20

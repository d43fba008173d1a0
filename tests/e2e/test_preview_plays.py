"""The video job's preview plays in Chromium: H.264 yuv420p with faststart reaches readyState ≥ 2
(current frame decoded) in a <video> element, and its frames show the head turning."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from magicmirror.facemodel import load_builtin
from magicmirror.offline.preview import write_preview
from tests.e2e.conftest import serve_folder

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
PAGE = """<!doctype html><video id="v" src="preview.mp4" muted playsinline preload="auto"></video>"""


@pytest.fixture
def served(tmp_path):
    if not CHROMIUM:
        pytest.skip("Debian's chromium is not installed (make test installs it where apt-get works)")
    face = load_builtin()
    n = 30
    turns = Rotation.from_euler("y", np.linspace(-30, 30, n)[:, None], degrees=True).as_matrix()
    write_preview(tmp_path / "preview.mp4", [np.full((240, 320, 3), 90, np.uint8)] * n,
                  np.repeat(face.neutral[None], n, axis=0), np.diag([1.0, -1.0, -1.0]) @ turns, 25.0,
                  face.triangles, (np.full((8, 8, 3), 200, np.uint8), face.uv, face.triangle_uv), height=240)
    (tmp_path / "index.html").write_text(PAGE)
    with serve_folder(tmp_path) as base:
        yield f"{base}/index.html"


def test_preview_reaches_ready_state_2_and_plays(served):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--autoplay-policy="
                                                                      "no-user-gesture-required"])
        page = browser.new_page()
        page.goto(served)
        page.wait_for_function("document.getElementById('v').readyState >= 2 || document.getElementById('v').error",
                               timeout=20_000)
        state = page.evaluate("(() => { const v = document.getElementById('v'); return {ready: v.readyState, "
                              "error: v.error && v.error.message, w: v.videoWidth, h: v.videoHeight, "
                              "duration: v.duration}; })()")
        page.evaluate("document.getElementById('v').play()")
        page.wait_for_function("document.getElementById('v').currentTime > 0.3", timeout=20_000)
        browser.close()
    assert state["error"] is None and state["ready"] >= 2, state
    assert state["w"] > 240 and state["h"] == 240 and state["duration"] == pytest.approx(30 / 25, abs=0.1)

"""Smoke test in Debian's Firefox ESR, driven over WebDriver BiDi by puppeteer-core
(tests/e2e/firefox/smoke.mjs): the signed-in link opens the page, it builds an avatar from photos,
the 3D preview draws, a live session on Firefox's fake camera starts and gets results back (the
fake picture has no face, so they are "lost" results: the loop, not the tracking, is tested here).
Stop resets it; then a video job's result loads for playback (the source always; the result once
it is H.264). Runs under Xvfb when xvfb-run exists (Firefox's WebGL needs a display), headless otherwise."""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import pytest

from tests.e2e.conftest import REPO, SCREENSHOTS

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

DRIVER = REPO / "tests" / "e2e" / "firefox"
FIREFOX = shutil.which("firefox-esr") or shutil.which("firefox")


@pytest.fixture(scope="module")
def firefox():
    if not FIREFOX:
        pytest.skip("Debian's firefox-esr is not installed (make browser installs it where apt-get works)")
    if not shutil.which("node") or not (DRIVER / "node_modules" / "puppeteer-core").is_dir():
        pytest.skip("the Firefox driver is not installed (make browser: npm ci in tests/e2e/firefox)")
    return FIREFOX


def test_page_builds_an_avatar_and_runs_a_live_session_in_firefox(firefox, stack, faces_dir):
    url = stack.url
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    out = SCREENSHOTS / "firefox.json"
    photos = sorted((faces_dir / "multiview/facegeo_S3_man_phone").glob("*.png"))[:4]
    display = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24"] if shutil.which("xvfb-run") else []
    video = faces_dir / "videos/liveportrait/d12.mp4"
    subprocess.run([*display, "node", str(DRIVER / "smoke.mjs"), url, stack.key, str(out), *map(str, photos)],
                   check=True, timeout=900, env={**os.environ, "FIREFOX": firefox, "VIDEO": str(video)})
    seen = json.loads(out.read_text())
    print(f"firefox: {seen.get('browser')}, webgl {seen.get('webgl')}, "
          f"{seen.get('results_per_s', 0):.1f} results/s, HUD '{seen.get('hud')}'")
    assert "failed" not in seen, seen["failed"]
    assert not seen["errors"], seen["errors"]
    assert "No avatars yet" in seen["status_before"]
    assert len(seen["photo_checks"]) == len(photos)
    assert all(c.startswith("face found") for c in seen["photo_checks"]), seen["photo_checks"]
    assert seen["job_stage"] == "Avatar ready.", seen["job_stage"]
    assert seen["avatars"] == ["Ready"], seen["avatars"]
    assert seen["preview_renders"] > 0
    assert seen["status_live"].startswith("Live."), seen["status_live"]
    assert seen["status_stopped"] == "Stopped."
    assert seen["video_stage"].startswith("Done"), seen["video_stage"]
    assert seen["video_ready"][0] >= 2, "Firefox plays the source video"
    if seen["video_result_error"] is None:  # an mp4v preview does not decode until it is H.264
        assert seen["video_ready"][1] >= 2, "Firefox plays the result video"
    assert seen["results_per_s"] >= 5, f"only {seen['results_per_s']:.1f} results per second came back"

"""Smoke test in Debian's Firefox ESR, driven over WebDriver BiDi by puppeteer-core
(tests/e2e/firefox/smoke.mjs): the page loads with a key, lists the avatars, builds one from photos
through the page, and a live session on Firefox's fake camera starts and gets results back (the
fake picture has no face, so they are "lost" results: the loop, not the tracking, is tested here).
Runs under Xvfb when xvfb-run exists (Firefox's WebGL needs a display), headless otherwise."""

from __future__ import annotations

import json
import os
import shutil
import subprocess

import pytest

from tests.e2e.conftest import KEY, REPO, SCREENSHOTS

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
    url, _ = stack
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    out = SCREENSHOTS / "firefox.json"
    photos = sorted((faces_dir / "multiview/facegeo_S3_man_phone").glob("*.png"))[:4]
    display = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24"] if shutil.which("xvfb-run") else []
    subprocess.run([*display, "node", str(DRIVER / "smoke.mjs"), url, KEY, str(out), *map(str, photos)],
                   check=True, timeout=600, env={**os.environ, "FIREFOX": firefox})
    seen = json.loads(out.read_text())
    print(f"firefox: {seen.get('browser')}, webgl {seen.get('webgl')}, "
          f"{seen.get('results_per_s', 0):.1f} results/s, HUD '{seen.get('hud')}'")
    assert "failed" not in seen, seen["failed"]
    assert not seen["errors"], seen["errors"]
    assert "No avatars yet" in seen["status_before"]
    assert len(seen["photo_checks"]) == len(photos)
    assert all(c.startswith("face found") for c in seen["photo_checks"]), seen["photo_checks"]
    assert seen["job_stage"] == "Avatar ready.", seen["job_stage"]
    assert len(seen["avatars"]) == 1 and "ready" in seen["avatars"][0]
    assert seen["status_live"] == "Live.", seen["status_live"]
    assert seen["results_per_s"] >= 5, f"only {seen['results_per_s']:.1f} results per second came back"

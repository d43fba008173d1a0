"""End to end through Debian's Chromium: the page creates an avatar from photos, then runs a live
session fed by Chromium's fake webcam (a real face video converted to .y4m)."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import pytest

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats.gltf_builder import parse_glb, read_accessor
from magicmirror.formats.gltf_validation import validate_gltf, validator_available
from tests.e2e.conftest import KEY, SCREENSHOTS
from tests.e2e.y4m import video_to_y4m

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _tree_cpu_s(root: int, match: str = "") -> float:
    """CPU seconds (user + system) used so far by the descendants of `root` whose command line
    contains `match`, from /proc."""
    parent, cpu, cmd = {}, {}, {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmd[int(stat.parent.name)] = (stat.parent / "cmdline").read_bytes().decode(errors="replace")
        except (OSError, IndexError):
            continue
        pid = int(stat.parent.name)
        parent[pid], cpu[pid] = int(fields[1]), (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def below(pid: int) -> bool:
        while pid in parent and pid > 1:
            pid = parent[pid]
            if pid == root:
                return True
        return False

    return sum(c for pid, c in cpu.items() if match in cmd.get(pid, "") and below(pid))


@pytest.fixture(scope="module")
def browser(faces_dir, tmp_path_factory):
    if not CHROMIUM:
        pytest.skip("Debian's chromium is not installed (make test installs it where apt-get works)")
    from playwright.sync_api import sync_playwright

    y4m = tmp_path_factory.mktemp("webcam") / "webcam.y4m"
    frames = video_to_y4m(faces_dir / "videos/liveportrait/d12.mp4", y4m)
    assert frames > 100
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
            f"--use-file-for-fake-video-capture={y4m}",
        ])
        yield b
        b.close()


def test_create_avatar_then_live_session(browser, stack, faces_dir):
    stack, services_pid = stack
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{stack}/?key={KEY}")
    page.wait_for_selector("text=No avatars yet", timeout=15_000)

    photos = sorted((faces_dir / "multiview/facegeo_S3_man_phone").glob("*.png"))
    page.set_input_files("#photo-input", [str(p) for p in photos])
    page.wait_for_function("document.querySelectorAll('#photo-list li').length === 6")
    page.wait_for_function(
        "[...document.querySelectorAll('#photo-list li div')].every(d => d.textContent.startsWith('face found'))",
        timeout=30_000)
    page.screenshot(path=str(SCREENSHOTS / "1-photos.png"))
    page.click("#create-submit")
    page.wait_for_function("document.querySelector('#job-stage').textContent === 'Avatar ready.'",
                           timeout=240_000)
    progress = page.eval_on_selector("#job-progress", "e => e.value")
    assert progress == pytest.approx(1.0)

    page.wait_for_function("document.querySelector('#live-avatar').options.length === 1")
    page.click("#live-start")
    page.wait_for_function("window.mm.live && window.mm.live.rate.rate(performance.now()) > 0", timeout=60_000)
    time.sleep(6)  # steady state
    # Over 5 s: frames the 3D view drew (the fps the HUD shows) and results that arrived.
    # CPU per result, the browser's processes and the services': comparable across loads.
    counts = "[window.mm.viewer.renders, window.mm.live.results, performance.now()]"
    cpu = lambda: (_tree_cpu_s(os.getpid(), "chromium"), _tree_cpu_s(services_pid))  # noqa: E731
    (d0, n0, t0), load0, (b0, s0) = page.evaluate(counts), os.getloadavg(), cpu()
    time.sleep(5)
    (d1, n1, t1), load, (b1, s1) = page.evaluate(counts), os.getloadavg(), cpu()
    rate, drawn = (n1 - n0) / ((t1 - t0) / 1000), (d1 - d0) / ((t1 - t0) / 1000)
    browser_ms, services_ms = 1000 * (b1 - b0) / max(1, n1 - n0), 1000 * (s1 - s0) / max(1, n1 - n0)
    hud = page.text_content("#hud")
    shown_fps = float(page.text_content("#hud-fps").split()[0])
    a = page.evaluate("Array.from(window.mm.viewer.snapshotPixels())")
    time.sleep(0.5)
    b = page.evaluate("Array.from(window.mm.viewer.snapshotPixels())")
    page.screenshot(path=str(SCREENSHOTS / "2-live-page.png"), full_page=True)
    page.locator("#stage").screenshot(path=str(SCREENSHOTS / "2-live.png"))
    print(f"e2e live: {rate:.1f} results/s, {drawn:.1f} frames drawn/s, HUD '{hud}', load {load[0]:.2f}, "
          f"CPU per result: browser {browser_ms:.1f} ms, services {services_ms:.1f} ms")
    # Recorded, not asserted: the CI machine is shared, so the fps the HUD shows varies with the load.
    (SCREENSHOTS / "e2e.json").write_text(json.dumps({
        "results_per_s": round(rate, 2), "frames_drawn_per_s": round(drawn, 2), "hud_fps": shown_fps,
        "hud": hud, "load_average_1min": [round(load0[0], 2), round(load[0], 2)], "cpus": os.cpu_count(),
        "cpu_ms_per_result": {"browser": round(browser_ms, 1), "services": round(services_ms, 1)},
        "browser": f"chromium {browser.version}", "webgl": page.evaluate(
            "[window.mm.viewer.glRenderer, document.querySelector('#canvas3d').width,"
            " document.querySelector('#canvas3d').height]"), "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())},
        indent=1) + "\n")
    # A take of 45 results (1.5 s at 30 per second), downloaded as the avatar's animated GLB and as JSON.
    start = page.evaluate("window.mm.live.results")
    page.click("#record")
    page.wait_for_function(f"window.mm.live.results >= {start + 45}", timeout=30_000)
    page.click("#record")
    with page.expect_download() as got:
        page.click("#take-glb")
    glb = got.value.path().read_bytes()
    with page.expect_download() as got:
        page.click("#take-json")
    take = json.loads(got.value.path().read_text())
    page.click("#live-stop")
    assert glb[:4] == b"glTF", glb[:16]
    doc, binary = parse_glb(glb)
    anim = doc["animations"][-1]
    keys = read_accessor(doc, binary, anim["samplers"][0]["input"])
    assert len(take["frames"]) >= 30 and len(keys) == len(take["frames"])
    assert doc["meshes"][0]["extras"]["targetNames"] == take["names"]
    assert {c["target"]["path"] for c in anim["channels"]} == {"weights", "rotation", "translation"}
    assert take["names"] == list(APPLE_NAMES) and take["format"] == "magicmirror.take"
    (SCREENSHOTS / "take.glb").write_bytes(glb)
    if validator_available():
        report = validate_gltf(SCREENSHOTS / "take.glb")
        assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]
    assert rate >= 20, f"only {rate:.1f} results per second"
    assert sum(abs(x - y) for x, y in zip(a, b, strict=True)) > 0, "the 3D canvas did not change between frames"
    face = sum(1 for i in range(0, len(a), 4) if abs(a[i] - 32) + abs(a[i + 1] - 36) + abs(a[i + 2] - 40) > 30)
    assert face > 0.5 * len(a) / 4, "the centre of the 3D view is background, not the face"

    assert not errors, errors

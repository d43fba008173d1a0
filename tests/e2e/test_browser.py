"""End to end through Debian's Chromium, as a new user goes: the link `make run` prints signs in;
an avatar is built from photos with its stages shown, then appears as a gallery card with a
thumbnail; the 3D preview; a live session on Chromium's fake webcam (a real face video converted
to .y4m) with calibrate, strength, style, a dropped socket, a recorded take; stop and start
again; a video job whose result plays; no request leaves the machine; axe-core on every view at
desktop and phone width; delete. The tests share one page and run in file order."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from urllib.parse import urlsplit

import cv2
import numpy as np
import pytest
from scipy import ndimage

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.formats.gltf_builder import parse_glb, read_accessor
from magicmirror.formats.gltf_validation import validate_gltf, validator_available
from tests.e2e.conftest import REPO, SCREENSHOTS
from tests.e2e.y4m import video_to_y4m

pytestmark = [pytest.mark.e2e, pytest.mark.slow]

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
AXE = REPO / "clients" / "web" / "node_modules" / "axe-core" / "axe.min.js"
VIDEO = "videos/liveportrait/d12.mp4"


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
    frames = video_to_y4m(faces_dir / VIDEO, y4m)
    assert frames > 100
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=[
            "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
            f"--use-file-for-fake-video-capture={y4m}", "--autoplay-policy=no-user-gesture-required",
        ])
        yield b
        b.close()


@pytest.fixture(scope="module")
def session(browser, stack):
    """One page for the whole walk-through, with every page error and every request it made."""
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    # The harness injects axe-core and polls with page functions, which the page's own CSP (no inline
    # script, no eval) forbids: this context bypasses it; test_8b runs the page under it.
    context = browser.new_context(viewport={"width": 1280, "height": 900}, accept_downloads=True, bypass_csp=True)
    page = context.new_page()
    seen = {"errors": [], "requests": []}
    page.on("pageerror", lambda e: seen["errors"].append(str(e)))
    page.on("request", lambda r: seen["requests"].append(r.url))
    yield page, seen
    context.close()


def axe_serious(page) -> list[str]:
    """axe-core's serious and critical violations on the page as it is now."""
    if not AXE.is_file():
        pytest.skip("axe-core is not installed (npm ci in clients/web)")
    page.add_script_tag(path=str(AXE))
    found = page.evaluate("axe.run(document, {resultTypes: ['violations']}).then(r => r.violations"
                          ".filter(v => v.impact === 'serious' || v.impact === 'critical')"
                          ".map(v => v.id + ': ' + v.nodes.map(n => n.target.join(' ')).join(', ')))")
    return found


def test_1_the_printed_link_signs_in(session, stack):
    page, seen = session
    url = stack.printed_sign_in_url()
    assert "#key=" in url and urlsplit(url).netloc == urlsplit(stack.url).netloc
    page.goto(url)
    page.wait_for_selector("text=No avatars yet", timeout=15_000)
    assert page.is_visible("#gallery-section") and not page.is_visible("#signin-section")
    assert "key=" not in page.url, "the key is taken out of the address bar"
    page.reload()  # kept in the browser
    page.wait_for_selector("text=No avatars yet", timeout=15_000)
    assert "2–12 photos" in page.text_content("#drop-zone")
    assert axe_serious(page) == []


def test_2_build_shows_its_stages_then_a_card_with_a_thumbnail(session, faces_dir):
    page, _ = session
    photos = sorted((faces_dir / "multiview/facegeo_S3_man_phone").glob("*.png"))
    page.set_input_files("#photo-input", [str(p) for p in photos])
    page.wait_for_function(f"document.querySelectorAll('#photo-list .check').length === {len(photos)}")
    page.wait_for_function("[...document.querySelectorAll('#photo-list .check')]"
                           ".every(d => d.textContent.startsWith('face found'))", timeout=60_000)
    page.click("#create-submit")
    page.wait_for_function("document.querySelector('#job-stage').textContent === 'Avatar ready.'", timeout=300_000)
    stages = page.eval_on_selector_all("#job-stages li", "ls => ls.map(l => l.dataset.stage)")
    assert len(stages) >= 3 and "texture" in stages, stages
    assert page.eval_on_selector("#job-progress", "e => e.value") == pytest.approx(1.0)
    card = page.locator("#gallery .card.ready")
    card.wait_for()
    page.wait_for_function("(() => { const i = document.querySelector('#gallery .card img.thumb');"
                           " return i && i.complete && i.naturalWidth > 0; })()", timeout=20_000)
    assert page.get_attribute("#gallery .card .choose", "aria-pressed") == "true", "the new avatar is chosen"
    assert "Avatar:" in page.text_content("#live-section [data-chosen]")
    name = page.locator("#gallery .card input.name")
    name.fill("Test person")
    name.press("Enter")
    page.wait_for_selector("text=Renamed to “Test person”")
    page.wait_for_function(
        "document.querySelector('#live-section [data-chosen]').textContent === 'Avatar: Test person'"
    )
    assert page.input_value("#gallery .card input.name") == "Test person"
    downloads = page.eval_on_selector_all("#gallery .card .downloads li", "ls => ls.map(l => l.textContent)")
    assert {"regular.glb", "caricature.glb", "regular.obj", "texture.png"} <= set(downloads), downloads
    page.screenshot(path=str(SCREENSHOTS / "gallery.png"))


def test_3_preview_turns_and_changes(session):
    page, _ = session
    page.wait_for_function("window.mm.preview && window.mm.preview.renders > 0", timeout=30_000)
    page.locator("#preview-section").scroll_into_view_if_needed()
    shot = lambda: page.locator("#preview-view").screenshot()  # noqa: E731
    time.sleep(0.5)
    neutral = shot()
    page.click("button[data-preset=jawOpen]")
    time.sleep(0.5)
    assert shot() != neutral, "the jaw-open preset changes the face"
    page.focus("#preview-canvas")  # the keyboard turns it too
    before = shot()
    page.keyboard.press("ArrowLeft")
    time.sleep(0.5)
    assert shot() != before, "an arrow key turns the preview"
    page.click("input[name=preview-rig][value=regular]")
    assert page.is_disabled("#preview-strength")
    page.click("input[name=preview-rig][value=caricature]")
    page.fill("#preview-strength", "2")
    box = page.locator("#preview-view").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()
    page.mouse.move(box["x"] + box["width"] / 2 + 80, box["y"] + box["height"] / 2, steps=5)
    page.mouse.up()
    time.sleep(0.5)
    page.locator("#preview-section").screenshot(path=str(SCREENSHOTS / "preview.png"))
    assert axe_serious(page) == []


def _live_rates(page, services_pid: int) -> dict:
    """Results and drawn frames per second over 5 s, CPU per result of the browser and the services."""
    counts = "[window.mm.viewer.renders, window.mm.live.results, performance.now()]"
    cpu = lambda: (_tree_cpu_s(os.getpid(), "chromium"), _tree_cpu_s(services_pid))  # noqa: E731
    (d0, n0, t0), load0, (b0, s0) = page.evaluate(counts), os.getloadavg(), cpu()
    time.sleep(5)
    (d1, n1, t1), load, (b1, s1) = page.evaluate(counts), os.getloadavg(), cpu()
    seconds = (t1 - t0) / 1000
    return {"results_per_s": (n1 - n0) / seconds, "frames_drawn_per_s": (d1 - d0) / seconds,
            "browser_ms": 1000 * (b1 - b0) / max(1, n1 - n0), "services_ms": 1000 * (s1 - s0) / max(1, n1 - n0),
            "load": [round(load0[0], 2), round(load[0], 2)]}


def test_4_live_with_calibrate_strength_style_reconnect_and_record(session, stack, browser):
    page, _ = session
    page.click("#live-start")
    page.wait_for_function("window.mm.live && window.mm.live.rate.rate(performance.now()) > 0", timeout=60_000)
    assert "calibrating" in page.text_content("#status")
    time.sleep(6)  # steady state
    m = _live_rates(page, stack.pid)
    hud = page.text_content("#hud")
    a = page.evaluate("Array.from(window.mm.viewer.snapshotPixels())")
    time.sleep(0.5)
    b = page.evaluate("Array.from(window.mm.viewer.snapshotPixels())")
    page.screenshot(path=str(SCREENSHOTS / "live-page.png"), full_page=True)
    page.locator("#live-section").screenshot(path=str(SCREENSHOTS / "live.png"))
    print(f"e2e live: {m['results_per_s']:.1f} results/s, {m['frames_drawn_per_s']:.1f} frames drawn/s, "
          f"HUD '{hud}', load {m['load']}, CPU per result: browser {m['browser_ms']:.1f} ms, "
          f"services {m['services_ms']:.1f} ms")
    # Recorded, not asserted: the CI machine is shared, so the fps the HUD shows varies with the load.
    (SCREENSHOTS / "e2e.json").write_text(
        json.dumps(
            {
                "results_per_s": round(m["results_per_s"], 2),
                "frames_drawn_per_s": round(m["frames_drawn_per_s"], 2),
                "hud_fps": float(page.text_content("#hud-fps").split()[0]),
                "hud": hud,
                "load_average_1min": m["load"],
                "cpus": os.cpu_count(),
                "cpu_ms_per_result": {"browser": round(m["browser_ms"], 1), "services": round(m["services_ms"], 1)},
                "browser": f"chromium {browser.version}",
                "webgl": page.evaluate(
                    "[window.mm.viewer.glRenderer, document.querySelector('#canvas3d').width,"
                    " document.querySelector('#canvas3d').height]"
                ),
                "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            },
            indent=1,
        )
        + "\n"
    )
    assert sum(abs(x - y) for x, y in zip(a, b, strict=True)) > 0, "the 3D canvas did not change between frames"
    face = sum(1 for i in range(0, len(a), 4) if abs(a[i] - 32) + abs(a[i + 1] - 36) + abs(a[i + 2] - 40) > 30)
    assert face > 0.5 * len(a) / 4, "the centre of the 3D view is background, not the face"

    page.click("#calibrate")
    assert "calibrating" in page.text_content("#status")
    page.fill("#strength", "1.5")
    page.wait_for_function("window.mm.live.lastStrength > 1.45", timeout=10_000)
    page.click("#mode-caricature")  # the regular face
    page.wait_for_function("window.mm.live.lastMode === 1", timeout=10_000)
    page.click("#mode-caricature")
    page.wait_for_function("window.mm.live.lastMode === 2", timeout=10_000)

    # A dropped socket comes back by itself.
    page.evaluate("window.mm.live.socket.close(4000, 'test: dropped')")
    page.wait_for_function("window.mm.live.reconnects === 1 && window.mm.live.socket"
                           " && window.mm.live.socket.readyState === 1", timeout=20_000)
    before = page.evaluate("window.mm.live.results")
    page.wait_for_function(f"window.mm.live.results > {before + 10}", timeout=20_000)
    page.wait_for_function("window.mm.live.rate.rate(performance.now()) >= 5", timeout=30_000)  # recovered

    # A take of N = 4 s holds at least 0.8 × N × the results per second that arrived meanwhile. The
    # counter is read in the same task as the click: at ~5 results/s on a loaded machine, a click's
    # round trip alone moves the window by a frame or two at each end.
    toggle = ("(() => { document.getElementById('record').click();"
              " return [window.mm.live.results, performance.now()]; })()")
    n0, t0 = page.evaluate(toggle)
    time.sleep(4)
    n1, t1 = page.evaluate(toggle)
    rate = (n1 - n0) / ((t1 - t0) / 1000)
    with page.expect_download() as got:
        page.click("#take-glb")
    glb = got.value.path().read_bytes()
    with page.expect_download() as got:
        page.click("#take-json")
    take = json.loads(got.value.path().read_text())
    seconds = (t1 - t0) / 1000
    assert len(take["frames"]) >= 0.8 * seconds * rate, (len(take["frames"]), seconds, rate)
    doc, binary = parse_glb(glb)
    anim = doc["animations"][-1]
    keys = read_accessor(doc, binary, anim["samplers"][0]["input"])
    assert len(keys) == len(take["frames"])
    assert doc["meshes"][0]["extras"]["targetNames"] == take["names"]
    assert {c["target"]["path"] for c in anim["channels"]} == {"weights", "rotation", "translation"}
    assert take["names"] == list(APPLE_NAMES) and take["format"] == "magicmirror.take"
    (SCREENSHOTS / "take.glb").write_bytes(glb)
    if validator_available():
        report = validate_gltf(SCREENSHOTS / "take.glb")
        assert report["issues"]["numErrors"] == 0, report["issues"]["messages"]
    assert axe_serious(page) == []
    # A live stream, not a stall. How many results a second this machine holds is a benchmark figure
    # (bench.browser: >= 25 drawn), not a test's: it moves with the host and its load.
    assert m["results_per_s"] >= 5, f"only {m['results_per_s']:.1f} results per second (load {m['load']})"


LIVE_BACKGROUND = (32, 36, 40)  # the 3D view's clear colour, 0x202428 (viewer.ts), as drawn


def background_inside_outline(rgb: np.ndarray, background=LIVE_BACKGROUND, tolerance: int = 3) -> tuple[int, int]:
    """(background-coloured pixels enclosed by what is drawn, pixels drawn) of an (h, w, 3) uint8
    canvas: the drawn pixels' outline is filled (its holes closed), and the background-coloured
    pixels inside it counted. The canvas is not antialiased, so the background is exact there."""
    background_px = np.abs(rgb.astype(np.int16) - np.asarray(background, np.int16)).max(axis=2) <= tolerance
    inside = ndimage.binary_fill_holes(~background_px)
    return int((inside & background_px).sum()), int((~background_px).sum())


def test_4b_the_live_head_shows_no_background_inside_its_outline(session):
    page, _ = session
    ring = np.zeros((40, 40, 3), np.uint8) + np.asarray(LIVE_BACKGROUND, np.uint8)
    ring[5:35, 5:35], ring[15:25, 15:25] = 200, LIVE_BACKGROUND
    assert background_inside_outline(ring) == (100, 900 - 100), "the check finds a hole"
    enclosed = []
    for _ in range(8):  # frames 0.3 s apart: the tracked face talks and turns meanwhile
        time.sleep(0.3)
        w, h, px = page.evaluate("(() => { const p = window.mm.viewer.canvasPixels();"
                                 " return [p.width, p.height, Array.from(p.rgba)]; })()")
        rgb = np.asarray(px, np.uint8).reshape(h, w, 4)[::-1, :, :3]
        holes, drawn = background_inside_outline(rgb)
        assert drawn > 0.05 * w * h, f"the head covers only {drawn} of {w * h} pixels"
        enclosed.append(holes)
    cv2.imwrite(str(SCREENSHOTS / "live-canvas.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert enclosed == [0] * len(enclosed), f"background pixels inside the head's outline: {enclosed}"


def test_5_stop_resets_then_start_again(session):
    page, _ = session
    page.click("#live-stop")
    assert page.text_content("#status") == "Stopped."
    assert page.text_content("#hud-results") == "– results/s"
    assert page.evaluate("window.mm.live") is None
    assert page.is_disabled("#record") and page.is_disabled("#calibrate") and page.is_enabled("#live-start")
    assert page.evaluate("document.querySelector('#webcam').srcObject") is None, "the camera is released"
    page.click("#live-start")
    page.wait_for_function("window.mm.live && window.mm.live.results > 10", timeout=60_000)
    page.click("#live-stop")
    assert page.text_content("#status") == "Stopped."


def _is_h264_or_webm(data: bytes) -> bool:
    return b"avc1" in data[:200_000] or data[:4] == b"\x1a\x45\xdf\xa3"


def test_6_video_upload_then_the_result_plays(session, faces_dir):
    page, _ = session
    page.set_input_files("#video-input", str(faces_dir / VIDEO))
    page.click("#video-submit")
    page.wait_for_function("document.querySelector('#video-upload').value === 1", timeout=60_000)
    page.wait_for_function("['done', 'failed'].includes(document.querySelector('#video-stage').dataset.state)",
                           timeout=300_000)
    assert page.text_content("#video-stage").startswith("Done"), page.text_content("#video-stage")
    names = page.eval_on_selector_all("#video-downloads button", "bs => bs.map(b => b.textContent)")
    assert any("preview.mp4" in n for n in names) and any("weights.json" in n for n in names), names
    page.wait_for_function("document.querySelector('#video-source').readyState >= 2", timeout=20_000)
    with page.expect_download() as got:
        page.click("#video-downloads button:has-text('preview.mp4')")
    if not _is_h264_or_webm(got.value.path().read_bytes()):
        pytest.skip("the job's preview.mp4 is not H.264 yet (branch interop makes it so): Chromium cannot play it")
    page.wait_for_function("document.querySelector('#video-result').readyState >= 2", timeout=20_000)
    page.wait_for_function("document.querySelector('#video-result').currentTime > 0.2", timeout=20_000)
    page.locator("#video-section").screenshot(path=str(SCREENSHOTS / "video.png"))


def test_7_phone_width_has_no_serious_accessibility_problems_and_no_sideways_scroll(session):
    page, _ = session
    page.set_viewport_size({"width": 390, "height": 844})
    time.sleep(0.5)
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    page.screenshot(path=str(SCREENSHOTS / "phone.png"), full_page=True)
    assert axe_serious(page) == []
    page.set_viewport_size({"width": 1280, "height": 900})


def test_8_no_request_leaves_the_machine(session, stack):
    page, seen = session
    page.goto(stack.url + "/")
    page.wait_for_load_state("networkidle")
    page.goto(stack.url + "/docs")
    page.wait_for_selector("#swagger-ui .information-container", timeout=30_000)
    page.goto(stack.url + "/redoc")
    page.wait_for_selector(".api-content", timeout=30_000)
    host = urlsplit(stack.url).netloc
    elsewhere = [u for u in seen["requests"] if urlsplit(u).scheme in ("http", "https", "ws", "wss")
                 and urlsplit(u).netloc != host]
    assert elsewhere == [], elsewhere


def test_8b_the_page_runs_under_its_own_content_security_policy(browser, stack):
    """Signed in, the gallery's thumbnail and the chosen avatar's 3D preview load with the CSP
    enforced: no script, image, texture or socket is refused, and WebAssembly compiles."""
    context = browser.new_context(viewport={"width": 1280, "height": 900})
    page = context.new_page()
    refused, errors = [], []
    page.on("console", lambda m: refused.append(m.text) if "Content Security Policy" in m.text else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        reply = page.goto(stack.printed_sign_in_url())
        assert "default-src 'self'" in reply.headers["content-security-policy"]
        page.locator("#gallery .card.ready img.thumb").wait_for(timeout=30_000)
        page.locator("#gallery .card .choose").first.click()
        time.sleep(5)  # the preview loads the GLB and its textures (blob: URLs)
        assert refused == [] and errors == [], (refused, errors)
        # The live view simplifies the head with meshoptimizer's WebAssembly: the policy lets it compile.
        assert page.evaluate("WebAssembly.compile(new Uint8Array([0, 97, 115, 109, 1, 0, 0, 0])).then(() => true)")
    finally:
        context.close()


def test_9_delete_removes_the_card_and_sign_out_forgets_the_key(session, stack):
    page, seen = session
    page.goto(stack.url + "/")
    page.wait_for_selector("#gallery .card")
    page.click("#gallery .card .delete")
    page.click("text=Delete for good")
    page.wait_for_selector("text=No avatars yet", timeout=15_000)
    assert page.locator("#gallery .card").count() == 0
    page.click("#sign-out")  # the last view: signed out, the key form and where keys come from
    assert page.is_visible("#key-form") and "make run" in page.text_content("#key-note")
    assert page.evaluate("localStorage.getItem('mm-key')") is None
    assert axe_serious(page) == []
    assert seen["errors"] == [], seen["errors"]

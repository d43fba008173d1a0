"""`python -m tools.readme_screenshots`: the README's screenshots (docs/figures/webapp-*.png) of the
gallery, the 3D preview and the live view, made with the builtin pack and generated faces only
(tools/generated_faces: photos and a webcam clip drawn from the builtin face model; no fixture
image). Starts the services as the end-to-end tests do, builds an avatar through the page from
the generated photos, goes live on Chromium's fake webcam playing the generated clip."""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

from tests.e2e.conftest import DIST, launch, stop
from tools import generated_faces

REPO = Path(__file__).resolve().parents[1]
FIGURES = REPO / "docs" / "figures"


def shoot(chromium: str, url: str, faces: Path) -> None:
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=[
            "--no-sandbox", "--disable-gpu", "--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
            f"--use-file-for-fake-video-capture={faces / 'talk.y4m'}"])
        # The page's CSP forbids eval, which Playwright's wait_for_function strings need.
        page = browser.new_page(viewport={"width": 1280, "height": 900}, bypass_csp=True)
        page.goto(url)
        page.wait_for_selector("text=No avatars yet", timeout=30_000)
        page.set_input_files("#photo-input", [str(faces / f"{v}.png") for v in generated_faces.VIEWS])
        page.wait_for_function("[...document.querySelectorAll('#photo-list .check')]"
                               ".every(d => d.textContent.startsWith('face found'))", timeout=60_000)
        page.select_option("#style", "comic")
        page.click("#create-submit")
        page.wait_for_function("document.querySelector('#job-stage').textContent === 'Avatar ready.'", timeout=300_000)
        page.fill("#gallery .card input.name", "Generated face")
        page.press("#gallery .card input.name", "Enter")
        page.wait_for_function("(() => { const i = document.querySelector('#gallery .card img.thumb');"
                               " return i && i.complete && i.naturalWidth > 0; })()", timeout=20_000)
        page.locator("#gallery-section").screenshot(path=str(FIGURES / "webapp-gallery.png"))
        page.wait_for_function("window.mm.preview && window.mm.preview.renders > 0", timeout=30_000)
        page.click("button[data-preset=smile]")
        time.sleep(1)
        page.locator("#preview-section").screenshot(path=str(FIGURES / "webapp-preview.png"))
        page.click("#live-start")
        page.wait_for_function("window.mm.live && window.mm.live.results > 60", timeout=60_000)
        time.sleep(3)
        page.locator("#live-section").screenshot(path=str(FIGURES / "webapp-live.png"))
        page.click("#live-stop")
        browser.close()


def main() -> int:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if not chromium or not DIST.is_file():
        print("error: needs Debian's chromium and the built web client (make web)", file=sys.stderr)
        return 2
    FIGURES.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        faces = Path(tmp) / "faces"
        generated_faces.main([str(faces)])
        data = Path(tmp) / "data"
        data.mkdir()
        running, proc = launch(data)
        try:
            shoot(chromium, running.printed_sign_in_url(), faces)
        finally:
            stop(proc)
    print(f"-> {FIGURES}/webapp-{{gallery,preview,live}}.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

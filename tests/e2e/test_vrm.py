"""caricature.vrm in Chromium through @pixiv/three-vrm: it loads as VRM 1.0 with its meta, humanoid
head/neck/eye bones and expressions; setting aa, blink and jawOpen changes the mesh (vertices and
pixels). The VRM is made from the builtin rig, as an avatar build makes it from its caricature.glb."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.facemodel.library import builtin_blendshapes
from magicmirror.formats.glb import FaceMesh, face_mesh_glb
from magicmirror.formats.vrm import PRESETS, VrmMeta, vrm_from_glb
from tests.e2e.conftest import SCREENSHOTS, serve_folder

PAGE = Path(__file__).resolve().parent / "vrm"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture
def served(tmp_path):
    if not CHROMIUM:
        pytest.skip("Debian's chromium is not installed (make test installs it where apt-get works)")
    if not (PAGE / "node_modules" / "@pixiv" / "three-vrm").is_dir():
        pytest.skip("three-vrm is not installed (npm ci in tests/e2e/vrm, or make browser)")
    rig = builtin_blendshapes()
    glb = face_mesh_glb(FaceMesh(rig.b0 * np.float32(1.15), rig.triangles, rig.deltas, rig.names), "caricature")
    (tmp_path / "caricature.vrm").write_bytes(vrm_from_glb(glb, VrmMeta("e2e caricature", ("tester",))))
    (tmp_path / "index.html").write_text((PAGE / "index.html").read_text())
    (tmp_path / "node_modules").symlink_to(PAGE / "node_modules")
    with serve_folder(tmp_path) as base:
        yield f"{base}/index.html?vrm=caricature.vrm"


def test_three_vrm_loads_caricature_vrm_and_expressions_move_the_mesh(served):
    from playwright.sync_api import sync_playwright

    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--use-angle=swiftshader",
                                                                      "--enable-unsafe-swiftshader"])
        page = browser.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(served)
        page.wait_for_function("window.vrmInfo !== undefined", timeout=30_000)
        info = page.evaluate("window.vrmInfo")
        rest = page.evaluate("snap(null, 0)")
        page.screenshot(path=str(SCREENSHOTS / "vrm-rest.png"))
        changed = {}
        for name in ("aa", "blink", "jawOpen"):
            changed[name] = page.evaluate(f"snap('{name}', 1.0)")
            page.screenshot(path=str(SCREENSHOTS / f"vrm-{name}.png"))
        browser.close()
    assert not errors, errors
    assert info["metaName"] == "e2e caricature" and info["specVersion"] == "1"
    assert {"head", "neck", "leftEye", "rightEye", "hips"} <= set(info["bones"])
    assert set(PRESETS) <= set(info["expressions"]) and set(APPLE_NAMES) <= set(info["expressions"])
    assert rest["active"] == 0 and rest["displacement"] == 0
    background = np.array(rest["pixels"]).reshape(-1, 4)
    assert (np.abs(background[:, :3].astype(int) - (0x20, 0x24, 0x28)).sum(1) > 30).mean() > 0.05  # the face is drawn
    for name, snap in changed.items():
        assert snap["active"] > 0 and snap["displacement"] > 0.002, name  # > 2 mm somewhere on the face
        moved = np.abs(np.array(snap["pixels"]) - np.array(rest["pixels"])).reshape(-1, 4)[:, :3].sum(1) > 30
        assert moved.sum() > 20, f"{name}: the rendered face did not change"

"""The live view's own cost in the browser: the page's Viewer alone in headless Chromium, fed an
avatar's face shapes at 30 a second (as live results come), with no services and no webcam.

Builds clients/web/bench (the Viewer behind a tiny page), loads AVATAR/regular.glb and replays
its face under blendshape expressions and head turns; reports frames
drawn per second, Chromium's CPU per drawn frame (all its processes: page, GPU process with
SwiftShader) and the load average, and saves a screenshot of the canvas.
`python -m bench.live_view AVATAR_DIR [--seconds 5] [--shot out.png]` → bench/results/live_view.json.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import write_result
from tests.e2e.conftest import serve_folder

REPO = Path(__file__).resolve().parents[1]
WEB = REPO / "clients" / "web"
FPS = 30


def chromium_cpu_s(root: int) -> dict[str, float]:
    """CPU seconds (user + system) used so far by the chromium processes below `root`, from /proc,
    by process type (renderer: the page's JavaScript; gpu-process: WebGL in SwiftShader; browser)."""
    parent, cpu, cmd = {}, {}, {}
    tick = os.sysconf("SC_CLK_TCK")
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            cmd[int(stat.parent.name)] = (stat.parent / "cmdline").read_bytes()
        except (OSError, IndexError):
            continue
        pid = int(stat.parent.name)
        parent[pid], cpu[pid] = int(fields[1]), (int(fields[11]) + int(fields[12])) / tick

    def below(pid: int) -> bool:
        while pid in parent and pid > 1:
            pid = parent[pid]
            if pid == root:
                return True
        return False

    out: dict[str, float] = {}
    for pid, c in cpu.items():
        if b"chromium" in cmd.get(pid, b"") and below(pid):
            kind = re.search(rb"--type=([a-z-]+)", cmd[pid])
            name = kind.group(1).decode() if kind else "browser"
            out[name] = out.get(name, 0.0) + c
    return out


def face_feed(avatar: Path, n_frames: int = 90) -> dict:
    """n_frames face shapes (model-frame cm) of the avatar under a cycle of expressions, with head
    turns of ±20° yaw and the weights, as the live wire brings them."""
    with np.load(avatar / "blendshapes.npz") as z:
        b0, deltas, names = z["b0"], z["deltas"], [str(n) for n in z["names"]]
    t = np.arange(n_frames) / FPS
    weights = np.zeros((n_frames, len(names)), np.float32)
    for k, name in enumerate(("jawOpen", "mouthSmile_L", "mouthSmile_R", "eyeBlink_L", "eyeBlink_R", "browInnerUp")):
        if name in names:
            weights[:, names.index(name)] = 0.5 + 0.5 * np.sin(2 * np.pi * (t / 3 + k / 6))
    frames = b0[None] + np.einsum("fk,kvc->fvc", weights, deltas)
    yaw = np.radians(20) * np.sin(2 * np.pi * t / 3)
    rotations = []
    for a in yaw:  # model -> OpenCV camera: a turn about +Y, then y and z flipped (the camera looks along +z)
        c, s = np.cos(a), np.sin(a)
        rotations.append((np.diag([1.0, -1.0, -1.0]) @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])).ravel().tolist())
    return {"frames": frames.reshape(n_frames, -1).round(4).tolist(), "rotations": rotations,
            "names": names, "weights": weights.round(4).tolist()}


def build_page(out: Path) -> None:
    subprocess.run(["npx", "vite", "build", "bench", "--outDir", str(out), "--emptyOutDir", "--logLevel", "error"],
                   cwd=WEB, check=True)


def measure(avatar: Path, seconds: float, shot: Path | None, setup: str = "", page_dir: Path | None = None) -> dict:
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    glb = avatar / "regular.glb"  # its rest face is b0, which the feed moves (caricature.glb: the same meshes)
    feed = face_feed(avatar)
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        if page_dir:
            shutil.copytree(page_dir, tmp, dirs_exist_ok=True)
        else:
            build_page(Path(tmp))
        shutil.copy(glb, Path(tmp) / "avatar.glb")
        with serve_folder(Path(tmp)) as url:
            browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox", "--disable-gpu"])
            page = browser.new_page(viewport={"width": 1280, "height": 900})
            page.goto(url + "/index.html")
            page.wait_for_function("window.bench !== undefined")
            page.evaluate("f => window.bench.start('/avatar.glb', f)", feed)
            page.wait_for_function("window.bench.viewer.renders > 30", timeout=60_000)
            if setup:
                page.evaluate(setup)
            time.sleep(2)  # steady state
            counts = (
                "[window.bench.viewer.renders, performance.now(), window.bench.spent.apply, window.bench.spent.render]"
            )
            (d0, t0, a0, r0), c0, load0 = page.evaluate(counts), chromium_cpu_s(os.getpid()), os.getloadavg()[0]
            time.sleep(seconds)
            (d1, t1, a1, r1), c1, load1 = page.evaluate(counts), chromium_cpu_s(os.getpid()), os.getloadavg()[0]
            if shot:
                page.evaluate("window.bench.show(0)")
                time.sleep(0.5)
                page.locator("#canvas3d").screenshot(path=str(shot))
            gl = page.evaluate("[window.bench.viewer.glRenderer, document.querySelector('#canvas3d').width,"
                               " document.querySelector('#canvas3d').height]")
            parts = page.evaluate("window.bench.viewer.parts.map(p => [p.mesh.name, p.mesh.geometry.index.count / 3,"
                                  " p.live ? p.live.used.length : p.mesh.geometry.getAttribute('position').count])")
            page.evaluate("window.bench.stop()")
            browser.close()
    drawn = max(1, d1 - d0)
    per_kind = {k: round(1000 * (c1[k] - c0.get(k, 0.0)) / drawn, 2) for k in c1}
    return {"glb": glb.name, "frames_drawn_per_s": round(drawn / ((t1 - t0) / 1000), 2),
            "browser_cpu_ms_per_frame": round(sum(per_kind.values()), 2), "cpu_ms_per_frame_by_process": per_kind,
            "js_ms_per_frame": {"apply": round((a1 - a0) / drawn, 2), "render": round((r1 - r0) / drawn, 2)},
            "load_average_1min": [round(load0, 2), round(load1, 2)], "webgl": gl,
            "parts_triangles_vertices_drawn": parts,
            "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("avatar", type=Path, help="an avatar folder (magicmirror avatar build --out)")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--runs", type=int, default=1)
    ap.add_argument("--setup", default="", help="JavaScript run in the page once the avatar shows")
    ap.add_argument("--page", type=Path, help="a page built before (vite build bench), e.g. of another commit")
    ap.add_argument("--shot", type=Path, help="save the canvas here (PNG)")
    args = ap.parse_args(argv)
    runs = [measure(args.avatar, args.seconds, args.shot, args.setup, args.page) for _ in range(args.runs)]
    for r in runs:
        print(json.dumps(r))
    write_result("live_view", {"what": __doc__.splitlines()[0], "runs": runs})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The browser figures: the end-to-end tests' own measurements (tests/e2e), recorded.

Runs the Chromium end-to-end test (avatar built through the page, live session on a fake webcam
fed by a real face video) and the Firefox smoke test, each writing what it measured; collects
results/s, frames drawn per second (what the HUD shows as fps), CPU per result and the load average
each ran under into bench/results/browser.json. `python -m bench.browser [runs]`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.common import write_result

REPO = Path(__file__).resolve().parents[1]


def run_e2e(out: Path) -> int:
    env = {**os.environ, "MM_E2E_SCREENSHOTS": str(out)}
    return subprocess.call([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-q", "-s",
                            "tests/e2e"], cwd=REPO, env=env)


def main(argv: list[str]) -> int:
    runs = int(argv[0]) if argv else 1
    chromium, firefox, failures = [], [], 0
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as tmp:
            failures += run_e2e(Path(tmp)) != 0
            for name, into in (("e2e.json", chromium), ("firefox.json", firefox)):
                path = Path(tmp) / name
                if path.is_file():
                    into.append(json.loads(path.read_text()))
    if not chromium:
        print("no end-to-end measurement (browsers or ../shared missing?)")
        return 1
    firefox_runs = [{"browser": f.get("browser"), "webgl": f.get("webgl"), "hud": f.get("hud"),
                     "results_per_s": round(f.get("results_per_s", 0.0), 2), "failed": f.get("failed")}
                    for f in firefox]
    path = write_result("browser", {
        "what": "headless Chromium, live session on a fake webcam from a real face video; frames drawn "
                "per second is the fps the HUD shows. Firefox: its fake camera has no face, so its "
                "results are lost ones (the loop, not the tracking).",
        "chromium": chromium, "firefox": firefox_runs, "failed_runs": failures})
    for c in chromium:
        print(f"chromium: {c['results_per_s']} results/s, {c['frames_drawn_per_s']} drawn/s, "
              f"HUD {c['hud_fps']} fps, load {c['load_average_1min']}")
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

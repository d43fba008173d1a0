"""The services for the browser tests: `make run`'s launcher (Redis, gateway serving the built web
client, worker, tracking, translation) on a free port with a fresh data folder, one API key."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
DIST = REPO / "clients" / "web" / "dist" / "index.html"
SCREENSHOTS = Path(os.environ.get("MM_E2E_SCREENSHOTS", REPO / "var" / "e2e-screenshots"))
KEY = "e2e-key"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """(base URL, the launcher's pid)."""
    if not DIST.is_file():
        pytest.skip("the web client is not built (make web)")
    port = _free_port()
    data = tmp_path_factory.mktemp("e2e-data")
    env = {**os.environ, "MM_PORT": str(port), "MM_DATA_DIR": str(data), "MM_API_KEYS": f"{KEY}:e2e"}
    env.pop("REDIS_URL", None)
    log = (data / "launcher.log").open("wb")
    proc = subprocess.Popen([sys.executable, "-m", "services.launcher"], env=env, stdout=log,
                            stderr=subprocess.STDOUT, cwd=REPO)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/readyz", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            pass
        assert proc.poll() is None, (data / "launcher.log").read_text()[-3000:]
        time.sleep(0.3)
    else:
        proc.terminate()
        pytest.fail("the services did not become ready in 120 s")
    yield url, proc.pid
    proc.terminate()
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()



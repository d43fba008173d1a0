"""The services for the browser tests: `make run`'s launcher (Redis, gateway serving the built web
client, worker, tracking, translation) on a free port with a fresh data folder and the development
key, whose signed-in link the launcher prints (`Stack.printed_sign_in_url`)."""

from __future__ import annotations

import functools
import http.server
import os
import re
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
DIST = REPO / "clients" / "web" / "dist" / "index.html"
SCREENSHOTS = Path(os.environ.get("MM_E2E_SCREENSHOTS", REPO / "var" / "e2e-screenshots"))


@contextmanager
def serve_folder(folder: Path) -> Iterator[str]:
    """A quiet static HTTP server on a free loopback port for the test pages in `folder`: its base URL."""
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    handler.log_message = lambda *a: None
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Stack(NamedTuple):
    url: str
    pid: int  # the launcher's
    log: Path  # what the launcher printed
    key: str  # the development key the launcher made for the data folder

    def printed_sign_in_url(self, timeout_s: float = 30.0) -> str:
        """The signed-in link the launcher printed (it prints once every service is ready)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            found = re.search(r"open \(signed in\): (\S+)", self.log.read_text(errors="replace"))
            if found:
                return found.group(1)
            time.sleep(0.3)
        raise AssertionError(f"the launcher printed no sign-in link: {self.log.read_text()[-2000:]}")


def launch(data: Path) -> tuple[Stack, subprocess.Popen]:
    """Start the launcher on a free port with the data folder `data`; returns when /readyz answers."""
    port = _free_port()
    env = {**os.environ, "MM_PORT": str(port), "MM_DATA_DIR": str(data), "MM_ENV": "development"}
    for name in ("REDIS_URL", "LIVE_REDIS_URL", "MM_API_KEYS"):
        env.pop(name, None)
    log = (data / "launcher.log").open("wb")
    proc = subprocess.Popen([sys.executable, "-m", "services.launcher"], env=env, stdout=log,
                            stderr=subprocess.STDOUT, cwd=REPO)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/readyz", timeout=1).status_code == 200:
                return Stack(url, proc.pid, data / "launcher.log", (data / "dev-api-key").read_text().strip()), proc
        except httpx.HTTPError:
            pass
        if proc.poll() is not None:
            raise RuntimeError((data / "launcher.log").read_text()[-3000:])
        time.sleep(0.3)
    stop(proc)
    raise TimeoutError("the services did not become ready in 120 s")


def stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:
        proc.kill()


@pytest.fixture(scope="module")
def stack(tmp_path_factory):
    """The services, started by the launcher as `make run` starts them."""
    if not DIST.is_file():
        pytest.skip("the web client is not built (make web)")
    try:
        running, proc = launch(tmp_path_factory.mktemp("e2e-data"))
    except (RuntimeError, TimeoutError) as exc:
        pytest.fail(f"the services did not start: {exc}")
    yield running
    stop(proc)

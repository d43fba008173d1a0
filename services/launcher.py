"""`python -m services.launcher` (`make run`): the whole system on one machine.

Starts an embedded redis-server with persistence in MM_DATA_DIR/redis (unless REDIS_URL is
given) and, when neither REDIS_URL nor LIVE_REDIS_URL is given, a memory-only one for the live
session streams; then the gateway, MM_WORKERS workers and the live services (tracking, translation) as
child processes sharing one environment; prints the URL and the development API key; restarts a
child that dies (with backoff); stops everything in reverse order on Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx

from services.common.logging import configure_logging
from services.common.settings import GatewaySettings, LauncherSettings
from services.platform.connection import Backoff
from services.platform.redis_server import EmbeddedRedis

log = logging.getLogger("services.launcher")
LIVE_SERVICES = ("services.tracking", "services.translation")


@dataclass
class Child:
    """One service process, restarted with exponential backoff when it dies on its own."""

    name: str
    module: str
    env: dict[str, str]
    proc: subprocess.Popen | None = None
    restarts: list[float] = field(default_factory=list)
    next_start: float = 0.0

    def start(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", self.module], env=self.env)
        log.info("started %s (pid %d)", self.name, self.proc.pid)

    def check(self, now: float) -> None:
        if self.proc is None or self.proc.poll() is None:
            return
        if not self.next_start:
            self.restarts = [t for t in self.restarts if now - t < 60] + [now]
            delay = min(30.0, 0.5 * 2 ** (len(self.restarts) - 1))
            log.warning("%s exited with %s; restarting in %.1f s", self.name, self.proc.returncode, delay)
            self.next_start = now + delay
        elif now >= self.next_start:
            self.next_start = 0.0
            self.start()

    def stop(self, timeout_s: float = 10.0) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            log.warning("%s did not stop in %.0f s; killing it", self.name, timeout_s)
            self.proc.kill()
            self.proc.wait(5)


def plan_children(settings: GatewaySettings, env: dict[str, str], workers: int) -> list[Child]:
    children = [Child("gateway", "services.gateway", env)]
    children += [Child(f"worker-{i + 1}", "services.worker", env) for i in range(workers)]
    children += [Child(m.rsplit(".", 1)[1], m, env) for m in LIVE_SERVICES]
    return children


def restart_redis_if_dead(server: EmbeddedRedis, backoff: Backoff) -> bool:
    """Restart a crashed embedded Redis on the same port and folder (its AOF reloads the jobs);
    False while it is still down. The services reconnect by themselves."""
    if server.process is not None and server.process.poll() is None:
        backoff.reset()
        return True
    log.warning("embedded Redis exited (%s); restarting it", server.process.returncode if server.process else None)
    try:
        server.start()
        return True
    except (RuntimeError, TimeoutError, OSError) as exc:
        delay = backoff.wait()
        log.error("embedded Redis did not restart (%s); next try in %.1f s", exc, delay)
        return False


def wait_ready(url: str, children: list[Child], timeout_s: float = 60.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{url}/readyz", timeout=1.0).status_code == 200:
                return True
        except httpx.HTTPError:
            pass
        if children[0].proc and children[0].proc.poll() is not None:
            return False
        time.sleep(0.2)
    return False


def sign_in_url(url: str, key: str) -> str:
    """The page, signed in with `key`: in the fragment, which browsers never send to a server (nor
    put in logs or Referer headers); the page keeps it in localStorage."""
    return f"{url}/#key={key}"


def startup_banner(url: str, dev_key: str | None, services: list[str], key_path: Path | None = None) -> str:
    """What `make run` prints once every service is ready; dev_key: the data folder's development key
    (None when MM_API_KEYS is set). The console shows it on purpose: it is how a user signs in."""
    key_lines = (f"  open (signed in): {sign_in_url(url, dev_key)}\n  development API key: {dev_key}  "
                 f"(header X-API-Key; made for this data folder, kept in {key_path})"
                 if dev_key else "  API keys: as configured in MM_API_KEYS (sign in on the page with yours)")
    return (f"\n  Magic Mirror is running at {url}\n{key_lines}\n  API docs: {url}/docs\n"
            f"  services: {', '.join(services)}; Ctrl-C stops them\n")


def main() -> int:
    try:
        settings = LauncherSettings()  # validates keys: refuses the development default in production
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    os.umask(0o077)  # every file this system writes (and its children's: Redis, services) is private
    keys = settings.key_map()  # makes the data folder's development key on the first run
    configure_logging("launcher", settings.log_level, secrets=tuple(keys))
    settings.data_dir.mkdir(parents=True, exist_ok=True, mode=0o700)
    os.chmod(settings.data_dir, 0o700)
    servers: list[EmbeddedRedis] = []
    env = dict(os.environ)
    if not settings.redis_url:
        servers.append(
            EmbeddedRedis(settings.redis_dir, port=settings.redis_port, binary=settings.redis_server).start()
        )
        env["REDIS_URL"] = servers[0].url
        log.info("embedded Redis on port %d, persistence in %s", servers[0].port, settings.redis_dir)
        if not settings.live_redis_url:
            servers.append(
                EmbeddedRedis(settings.live_redis_dir, persistent=False, binary=settings.redis_server).start()
            )
            env["LIVE_REDIS_URL"] = servers[-1].url
            log.info("embedded live-bus Redis on port %d (memory only)", servers[-1].port)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    children = plan_children(settings, env, settings.workers)
    try:
        for child in children:
            child.start()
        url = f"http://{settings.host}:{settings.port}"
        if not wait_ready(url, children):
            log.error("the gateway did not become ready; see its log above")
            return 1
        dev_key = None if settings.api_keys else next(iter(keys))
        print(startup_banner(url, dev_key, [c.name for c in children], settings.dev_key_path), flush=True)
        backoffs = [Backoff(base_s=0.5, cap_s=10.0) for _ in servers]
        while not stop.wait(0.5):
            now = time.monotonic()
            # a list, not a generator: every server is checked (and restarted) on each tick
            if not all([restart_redis_if_dead(s, b) for s, b in zip(servers, backoffs, strict=True)]):
                continue
            for child in children:
                child.check(now)
    finally:
        for child in reversed(children):
            child.stop()
        for server in reversed(servers):
            server.stop()
        log.info("stopped")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

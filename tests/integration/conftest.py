"""Shared fixtures for integration tests: a real embedded Redis, the real gateway and worker
processes, started as subprocesses with their environment. Reuse them for any service:

    def test_x(stack):                       # Redis + gateway + one worker, fresh per test
        r = httpx.get(stack.url("/v1/avatars"), headers=stack.headers("a"))

    def test_y(stack_factory):               # build your own: no worker, two workers, ...
        stack = stack_factory(workers=0)
        extra = stack.start("services.tracking", MM_SOMETHING="1")

`stack.env` is the environment every service gets (REDIS_URL, MM_DATA_DIR, MM_API_KEYS, short
visibility timeout); `stack.redis` the EmbeddedRedis (stop/start/kill it to test outages);
`stack.r` a Redis client; `stack.storage` the artifact store the services write to.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import httpx
import pytest

from services.platform.connection import connect
from services.platform.redis_server import EmbeddedRedis, free_port
from services.platform.storage import LocalStorage

REPO = Path(__file__).resolve().parents[2]


class ServiceProcess:
    """`python -m <module>` with `env`, its stdout+stderr going to `log_path`."""

    def __init__(self, module: str, env: dict[str, str], log_path: Path, args: list[str] | None = None):
        self.module, self.env, self.log_path = module, env, log_path
        self.args = args or []
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> ServiceProcess:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", self.module, *self.args], cwd=REPO, env=self.env,
            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
        )
        log.close()
        return self

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def log(self, tail: int = 4000) -> str:
        return self.log_path.read_text(errors="replace")[-tail:] if self.log_path.exists() else ""

    def wait_until(self, ready: Callable[[], bool], timeout_s: float = 20.0, what: str = "ready") -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if not self.alive():
                raise RuntimeError(f"{self.module} exited ({self.proc.returncode}) before {what}:\n{self.log()}")
            try:
                if ready():
                    return
            except Exception:  # not answering yet
                pass
            time.sleep(0.1)
        raise TimeoutError(f"{self.module} not {what} within {timeout_s} s:\n{self.log()}")

    def wait_log(self, text: str, timeout_s: float = 20.0) -> None:
        self.wait_until(lambda: text in self.log(tail=1_000_000), timeout_s, what=f"logging {text!r}")

    def kill(self) -> None:
        """SIGKILL: a crash, with no chance to clean up."""
        if self.alive():
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(10)

    def stop(self, timeout_s: float = 10.0) -> int | None:
        if self.alive():
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self.kill()
        return self.proc.returncode if self.proc else None


def http_ok(url: str) -> Callable[[], bool]:
    return lambda: httpx.get(url, timeout=1.0).status_code == 200


def base_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("MM_") and k not in ("REDIS_URL", "LIVE_REDIS_URL")}
    env["PYTHONPATH"] = str(REPO)
    env["PYTHONUNBUFFERED"] = "1"
    env.update(extra)
    return env


API_KEYS = {"a": "test-key-tenant-a-0123456789", "b": "test-key-tenant-b-0123456789"}
TENANTS = {"a": "tenant-a", "b": "tenant-b"}
VISIBILITY_TIMEOUT_S = 2.0


def pytest_collection_modifyitems(items):
    for item in items:
        if "tests/integration" in str(item.fspath):
            item.add_marker(pytest.mark.integration)


class Stack:
    """Redis plus any service processes, all sharing one data folder and one environment.

    live_redis: the live streams on a second, memory-only Redis (LIVE_REDIS_URL), as the launcher
    runs them; `live_r` is its client (`r` itself without one)."""

    def __init__(self, root: Path, live_redis: bool = False) -> None:
        self.root = root
        self.redis = EmbeddedRedis(root / "data" / "redis").start()
        self.live_redis = EmbeddedRedis(root / "data" / "redis-live", persistent=False).start() if live_redis else None
        self.env = base_env(
            **({"LIVE_REDIS_URL": self.live_redis.url} if self.live_redis else {}),
            REDIS_URL=self.redis.url,
            MM_DATA_DIR=str(root / "data"),
            MM_API_KEYS=",".join(f"{API_KEYS[k]}:{TENANTS[k]}" for k in API_KEYS),
            MM_VISIBILITY_TIMEOUT_S=str(VISIBILITY_TIMEOUT_S),
            MM_POLL_BLOCK_MS="200",
            MM_ENV="development",
            MM_LOG_LEVEL="INFO",
        )
        self.processes: list[ServiceProcess] = []
        self.port: int | None = None
        self.r = connect(self.redis.url)
        self.live_r = connect(self.live_redis.url) if self.live_redis else self.r
        self.storage = LocalStorage(root / "data" / "store")
        self._count = 0

    def start(self, module: str, args: list[str] | None = None, **env: str) -> ServiceProcess:
        self._count += 1
        name = module.rsplit(".", 1)[-1]
        proc = ServiceProcess(module, {**self.env, **env}, self.root / "logs" / f"{self._count:02d}-{name}.log", args)
        self.processes.append(proc.start())
        return proc

    def start_gateway(self, **env: str) -> ServiceProcess:
        self.port = self.port or free_port()
        proc = self.start("services.gateway", MM_PORT=str(self.port), **env)
        proc.wait_until(http_ok(self.url("/readyz")), what="answering /readyz")
        return proc

    def start_worker(self, **env: str) -> ServiceProcess:
        proc = self.start("services.worker", **env)
        proc.wait_log("visibility timeout")
        return proc

    def url(self, path: str = "") -> str:
        assert self.port, "no gateway started"
        return f"http://127.0.0.1:{self.port}{path}"

    def headers(self, tenant: str = "a") -> dict[str, str]:
        return {"X-API-Key": API_KEYS[tenant]}

    def client(self, tenant: str = "a", timeout: float = 30.0) -> httpx.Client:
        return httpx.Client(base_url=self.url(), headers=self.headers(tenant), timeout=timeout)

    def logs(self) -> str:
        return "\n".join(f"--- {p.log_path.name}\n{p.log()}" for p in self.processes)

    def close(self) -> None:
        for proc in reversed(self.processes):
            proc.stop()
        self.r.close()
        self.redis.stop()
        if self.live_redis:
            self.live_r.close()
            self.live_redis.stop()


@pytest.fixture
def stack_factory(tmp_path, request):
    stacks: list[Stack] = []

    def make(gateway: bool = True, workers: int = 1, live_redis: bool = False, **env: str) -> Stack:
        stack = Stack(tmp_path / f"stack{len(stacks)}", live_redis=live_redis)
        stack.env.update(env)
        stacks.append(stack)
        if gateway:
            stack.start_gateway()
        for _ in range(workers):
            stack.start_worker()
        return stack

    yield make
    failed = getattr(request.node, "rep_call", None)
    for stack in stacks:
        if failed is not None and failed.failed:
            print(stack.logs())
        stack.close()


@pytest.fixture
def stack(stack_factory) -> Stack:
    """Redis + gateway + one worker."""
    return stack_factory()


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    setattr(item, f"rep_{rep.when}", rep)

"""`python -m services.launcher` (make run) end to end, and the CLI against a running gateway."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import httpx
import pytest
import redis

from services.platform.redis_server import free_port
from tests.integration.conftest import API_KEYS, REPO, base_env


def _port_open(port: int) -> bool:
    with socket.socket() as sock:
        return sock.connect_ex(("127.0.0.1", port)) == 0


def _redis_pid(port: int, password: str) -> int | None:
    import redis

    try:
        return int(redis.Redis(port=port, password=password, socket_connect_timeout=0.5).info()["process_id"])
    except (redis.ConnectionError, redis.BusyLoadingError):
        return None


def test_launcher_starts_everything_prints_url_and_key_and_stops_cleanly(tmp_path):
    port, redis_port = free_port(), free_port()
    env = base_env(MM_DATA_DIR=str(tmp_path / "data"), MM_PORT=str(port), MM_REDIS_PORT=str(redis_port))
    proc = subprocess.Popen([sys.executable, "-m", "services.launcher"], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines = []
    try:
        deadline = time.monotonic() + 90
        while not any("development API key" in line for line in lines):
            assert time.monotonic() < deadline and proc.poll() is None, "".join(lines)
            lines.append(proc.stdout.readline())
        text = "".join(lines)
        dev_key = (tmp_path / "data" / "dev-api-key").read_text().strip()  # random, per data folder
        assert f"http://127.0.0.1:{port}" in text and dev_key in text and len(dev_key) >= 32
        assert "mm-dev-key" not in text
        for private in (tmp_path / "data", tmp_path / "data" / "dev-api-key", tmp_path / "data" / "redis"):
            assert private.stat().st_mode & 0o077 == 0, private
        password = (tmp_path / "data" / "redis" / "redis.password").read_text().strip()
        with pytest.raises(redis.AuthenticationError):  # no password: refused
            redis.Redis(port=redis_port, socket_connect_timeout=1).ping()
        ready = httpx.get(f"http://127.0.0.1:{port}/readyz")
        assert ready.status_code == 200 and ready.json()["checks"]["live_redis"] == "ok"
        # the live bus is a second, memory-only server: no AOF, no snapshots
        live_dir = tmp_path / "data" / "redis-live"
        assert "appendonly no" in (live_dir / "redis.conf").read_text()
        assert not (live_dir / "appendonly.aof").exists()
        reply = httpx.get(f"http://127.0.0.1:{port}/v1/avatars", headers={"X-API-Key": dev_key})
        assert reply.status_code == 200 and reply.json() == {"avatars": []}
        assert _port_open(redis_port)
        assert (tmp_path / "data" / "redis" / "appendonly.aof").exists()
        # A crashed embedded Redis is restarted, and the gateway is ready again.
        pid = _redis_pid(redis_port, password)
        os.kill(pid, signal.SIGKILL)
        deadline = time.monotonic() + 20
        while True:
            try:
                if _redis_pid(redis_port, password) not in (None, pid) and \
                        httpx.get(f"http://127.0.0.1:{port}/readyz").status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline, "embedded Redis was not restarted"
            time.sleep(0.2)
    finally:
        proc.send_signal(signal.SIGTERM)
        rest = proc.communicate(timeout=40)[0]
    assert proc.returncode == 0, rest[-3000:]
    assert "stopped" in rest
    assert not _port_open(port) and not _port_open(redis_port)


def test_launcher_refuses_the_development_key_in_production(tmp_path):
    env = base_env(MM_DATA_DIR=str(tmp_path), MM_ENV="production")
    proc = subprocess.run([sys.executable, "-m", "services.launcher"], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0 and "MM_API_KEYS must be set" in proc.stderr


def _cli(stack, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "clients.python", "--url", stack.url(),
                           "--api-key", API_KEYS["a"], *args], cwd=REPO, env=stack.env,
                          capture_output=True, text=True, timeout=120)


def test_cli_covers_health_avatars_and_errors(stack, tmp_path):
    health = _cli(stack, "health")
    assert health.returncode == 0 and json.loads(health.stdout)["ready"]["ready"] is True
    listed = _cli(stack, "avatars", "list")
    assert listed.returncode == 0 and json.loads(listed.stdout) == []
    missing = _cli(stack, "avatars", "get", "nope")
    assert missing.returncode == 2 and "HTTP 404" in missing.stderr
    bad = tmp_path / "x.jpg"
    bad.write_bytes(b"nope")
    created = _cli(stack, "avatars", "create", str(bad), str(bad))
    assert created.returncode == 2 and "photo 1 (x.jpg)" in created.stderr

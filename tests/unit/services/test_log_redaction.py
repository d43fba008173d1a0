"""No secret in any log: the redaction filter, a real uvicorn gateway's own log lines, and the
end-of-run scan of every log (tests/log_secrets.py, run by tests/conftest.py)."""

from __future__ import annotations

import io
import logging
import threading
import time

import pytest
import uvicorn
from websockets.asyncio.client import connect

from services.common.logging import RedactSecrets, configure_logging, redact
from services.common.settings import GatewaySettings
from services.gateway.app import create_app
from services.platform.redis_server import free_port
from tests.log_secrets import secrets_in_logs
from tests.unit.services.conftest import KEYS


@pytest.mark.parametrize("line", [
    "GET /v1/x?key=SECRET123&vertices=f16", "WebSocket /v1/a/live?KEY=SECRET123", "x-api-key: SECRET123",
    "X-Api-Key=SECRET123", '{"api_key": "SECRET123"}', "ticket=SECRET123", "redis://:SECRET123@127.0.0.1:6379/0",
    "Authorization: Bearer SECRET123", "requirepass SECRET123" .replace(" ", ": "),
])
def test_key_shaped_values_are_redacted_in_any_case(line):
    assert "SECRET123" not in redact(line) and "[redacted]" in redact(line), redact(line)


def test_configured_secrets_are_redacted_wherever_they_appear():
    assert redact("the value unit-key-tenant-a-000000 leaked", (KEYS["a"],)) == "the value [redacted] leaked"
    record = logging.LogRecord("x", logging.INFO, __file__, 1, "got %s", (KEYS["a"],), None)
    RedactSecrets((KEYS["a"],)).filter(record)
    assert KEYS["a"] not in record.getMessage()


@pytest.fixture
def captured_root_log():
    """configure_logging as a service calls it, its stream swapped for a buffer; restored after."""
    root = logging.getLogger()
    saved = root.handlers[:], root.level
    configure_logging("gateway", "INFO", secrets=tuple(KEYS.values()))
    buffer = io.StringIO()
    root.handlers[0].setStream(buffer)
    yield buffer
    root.handlers[:], _ = saved
    root.setLevel(saved[1])


def test_the_gateway_under_uvicorn_logs_no_key(redis_server, tmp_path, captured_root_log):
    import asyncio

    settings = GatewaySettings(redis_url=redis_server.url, data_dir=tmp_path / "data", env="development",
                               api_keys=f"{KEYS['a']}:tenant-a", web_dist=tmp_path / "no-web")
    port = free_port()
    # The options services/gateway/__main__.py runs with: no access log, uvicorn's loggers left
    # to propagate to the root handler (where the filter is).
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port,
                                           log_level="info", access_log=False, log_config=None,
                                           server_header=False))
    threading.Thread(target=server.run, daemon=True).start()
    while not server.started:
        time.sleep(0.05)

    async def sessions():
        base = f"ws://127.0.0.1:{port}/v1/avatars/{'0' * 32}/live"
        for url in (f"{base}?key={KEYS['a']}", f"{base}?ticket={'1' * 32}"):  # a key where none belongs
            async with connect(url) as ws:
                await ws.recv()

    try:
        asyncio.run(sessions())
    finally:
        server.should_exit = True
        time.sleep(0.3)
    text = captured_root_log.getvalue()
    assert "WebSocket /v1/avatars/" in text, text  # uvicorn did log the URLs...
    assert KEYS["a"] not in text and "1" * 32 not in text and "[redacted]" in text, text  # ...without them


def test_the_end_of_run_scan_finds_a_key_in_a_log(tmp_path):
    (tmp_path / "a" / "logs").mkdir(parents=True)
    (tmp_path / "a" / "dev-api-key").write_text("made-for-this-folder-0123456789\n")
    (tmp_path / "a" / "logs" / "gateway.log").write_text("INFO ok\nINFO made-for-this-folder-0123456789\n")
    (tmp_path / "a" / "logs" / "worker.log").write_text("INFO nothing here\n")
    try:
        hits = secrets_in_logs(tmp_path)
    finally:  # planted on purpose: the end-of-run scan must not count it
        (tmp_path / "a" / "logs" / "gateway.log").unlink()
    assert [(p.rsplit("/", 1)[-1], s) for p, s in hits] == [("gateway.log", "made-f")]


def test_the_scan_skips_only_the_launchers_sign_in_banner(tmp_path):
    key = "made-for-this-folder-0123456789"
    (tmp_path / "dev-api-key").write_text(key + "\n")
    log = tmp_path / "launcher.log"
    log.write_text(f"  open (signed in): http://127.0.0.1:8000/#key={key}\n  development API key: {key}  (...)\n")
    try:
        assert secrets_in_logs(tmp_path) == []  # the banner shows the key on purpose
        log.write_text(log.read_text() + f"INFO gateway: request with {key}\n")
        assert [s for _, s in secrets_in_logs(tmp_path)] == [key[:6]]  # anywhere else it is a leak
    finally:  # planted on purpose: the end-of-run scan must not count it
        log.unlink()

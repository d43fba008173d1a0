"""Live sessions of clients that vanish are reaped, and one tenant cannot take every slot.

A real gateway (uvicorn on loopback) and a service instance (services.platform.runtime, with an
echo pipeline in place of tracking, capacity 8) on a real Redis. Each of 20 rounds: tenant A
opens its cap (4) and is refused a fifth with 4429 while tenant B still gets all 4 of its
sessions; then all 8 clients drop with a TCP reset, and every slot (the gateway's tenant sets,
the instance's workers, the session keys) must be free within 5 s. No key is left without an
expiry, and a service's write after the gateway deleted a session recreates nothing.
"""

from __future__ import annotations

import asyncio
import socket
import struct
import threading
import time

import cv2
import numpy as np
import pytest
import uvicorn
from websockets.asyncio.client import connect

from bench.loadgen import frame_message
from bench.testing_avatar import make_builtin_avatar
from magicmirror.proto_gen import live_pb2 as pb
from services.common.settings import GatewaySettings, LiveLimits
from services.gateway.app import create_app
from services.platform import bus
from services.platform.connection import connect as redis_connect
from services.platform.ownership import LeaseTiming
from services.platform.redis_server import free_port
from services.platform.runtime import Instance, Role
from tests.unit.services.conftest import KEYS

ROUNDS, CAPACITY, REAP_S = 20, 8, 5.0
JPEG = cv2.imencode(".jpg", np.full((16, 16, 3), 128, np.uint8))[1].tobytes()


class EchoPipeline:
    """One result per batch and a checkpoint, like TrackingPipeline, with a little work time so
    that writes are in flight when the gateway deletes the session."""

    def handle(self, payloads: list[bytes]) -> list[tuple[str, bytes]]:
        time.sleep(0.01)
        return [("out", pb.ServerMessage(result=pb.LiveResult(seq=len(payloads))).SerializeToString())]

    def checkpoint(self) -> dict[str, str]:
        return {"last_index": "1", "dropped": "0"}


@pytest.fixture
def rig(redis_server, tmp_path, monkeypatch):
    """(gateway port, Redis client, service instance, {tenant: avatar id})."""
    for name in ("MM_LIVE_MAX_SESSIONS_PER_TENANT", "MM_LIVE_NO_OWNER_S"):
        monkeypatch.delenv(name, raising=False)
    r = redis_connect(redis_server.url)
    r.flushall()
    settings = GatewaySettings(redis_url=redis_server.url, data_dir=tmp_path / "data", env="development",
                               api_keys=f"{KEYS['a']}:tenant-a,{KEYS['b']}:tenant-b",
                               web_dist=tmp_path / "no-web")
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port,
                                           log_level="warning", ws_ping_interval=2.0,
                                           ws_ping_timeout=2.0, lifespan="on"))
    threading.Thread(target=server.run, daemon=True).start()
    deadline = time.monotonic() + 20
    while not server.started:
        assert time.monotonic() < deadline, "the gateway did not start"
        time.sleep(0.05)
    storage = server.config.app.state.services.storage
    avatars = {t: make_builtin_avatar(r, storage, f"tenant-{t}").avatar_id for t in "ab"}
    raw = redis_connect(redis_server.url, decode_responses=False)  # the services' client: bytes
    instance = Instance(raw, Role("tracking", "in", wants=lambda info: True,
                                make_pipeline=lambda info, client: EchoPipeline()),
                        max_sessions=CAPACITY, timing=LeaseTiming(stagger_s=0.0, max_stagger_s=0.0))
    service = threading.Thread(target=instance.run, daemon=True)
    service.start()
    yield port, r, instance, avatars
    instance.stop()
    service.join(5)
    server.should_exit = True
    r.close()
    raw.close()


def _reset(ws) -> None:
    """Drop the connection as a crashed client or a pulled cable does: RST, no close frame."""
    sock = ws.transport.get_extra_info("socket")
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
    ws.transport.abort()


def _wait(condition, timeout_s: float) -> float:
    """Seconds until condition() held; inf if it did not within timeout_s."""
    start = time.monotonic()
    while not condition():
        if time.monotonic() - start > timeout_s:
            return float("inf")
        time.sleep(0.02)
    return time.monotonic() - start


def _open_keys_without_expiry(r) -> list[str]:
    """mm:live keys with no TTL, the service's index of session ids aside."""
    return [k for k in r.scan_iter("mm:live:*") if k != bus.SESSIONS and r.ttl(k) == -1]


async def _round(port: int, r, instance: Instance, avatars: dict[str, str]) -> dict:
    url = f"ws://127.0.0.1:{port}/v1/avatars/{{}}/live"
    cap = LiveLimits().max_sessions_per_tenant
    sockets = []
    for tenant in "ab":
        for i in range(cap):
            ws = await connect(url.format(avatars[tenant]), additional_headers={"X-API-Key": KEYS[tenant]})
            await ws.send(frame_message(i, JPEG, 16, 16))
            sockets.append(ws)
            if tenant == "a" and i == cap - 1:  # A at its cap: a fifth is refused, B is not
                counted = await asyncio.to_thread(
                    _wait, lambda: r.scard(bus.tenant_sessions_key("tenant-a")) == cap, 10.0)
                assert counted < float("inf"), r.scard(bus.tenant_sessions_key("tenant-a"))
                async with connect(url.format(avatars["a"]),
                                   additional_headers={"X-API-Key": KEYS["a"]}) as extra:
                    refused = pb.ServerMessage.FromString(await asyncio.wait_for(extra.recv(), 10))
                    await asyncio.wait_for(extra.wait_closed(), 10)
                    assert extra.close_code == 4429 and refused.error.code == pb.Error.TOO_MANY_SESSIONS
    held = await asyncio.to_thread(_wait, lambda: len(instance.workers) == 2 * cap and all(
        r.scard(bus.tenant_sessions_key(f"tenant-{t}")) == cap for t in "ab"), 10.0)
    assert held < float("inf"), (len(instance.workers), [r.scard(bus.tenant_sessions_key(f"tenant-{t}")) for t in "ab"])
    assert _open_keys_without_expiry(r) == []
    for ws in sockets:
        _reset(ws)
    freed = await asyncio.to_thread(_wait, lambda: not instance.workers and not any(
        r.scard(bus.tenant_sessions_key(f"tenant-{t}")) for t in "ab")
        and not list(r.scan_iter("mm:live:session:*")), REAP_S + 5)
    await asyncio.sleep(0.3)  # let any late write land
    state = {
        "workers": sorted(instance.workers),
        "sets": [sorted(r.smembers(bus.tenant_sessions_key(f"tenant-{t}"))) for t in "ab"],
        "sessions": [(k, r.hgetall(k), r.ttl(k)) for k in r.scan_iter("mm:live:session:*")],
    }
    return {"freed_s": freed, "leftover": _open_keys_without_expiry(r), "state": state}


def test_dropped_sessions_free_their_slots_and_tenants_do_not_starve(rig):
    port, r, instance, avatars = rig
    cap = LiveLimits().max_sessions_per_tenant
    assert 2 * cap <= CAPACITY, "a tenant's cap must leave room for another tenant"
    rounds = [asyncio.run(_round(port, r, instance, avatars)) for _ in range(ROUNDS)]
    freed = [x["freed_s"] for x in rounds]
    print(f"slots free after a TCP reset: max {max(freed):.2f} s, median {sorted(freed)[ROUNDS // 2]:.2f} s")
    assert max(freed) < REAP_S, [x for x in rounds if x["freed_s"] >= REAP_S]
    assert all(x["leftover"] == [] for x in rounds), [x["leftover"] for x in rounds]
    assert not list(r.scan_iter("mm:live:session:*")) and not list(r.scan_iter("mm:live:*:out"))


def test_a_write_after_the_session_was_deleted_recreates_nothing(redis_server):
    r = redis_connect(redis_server.url)
    r.flushall()
    info = bus.SessionInfo(session_id="ab" * 16, avatar_id="0" * 32, tenant="tenant-a",
                           blendshapes="/nowhere.npz", vertex_encoding=pb.VERTEX_FLOAT16,
                           translation="inline", created_ms=0)
    bus.create_session(r, info)
    raw = redis_connect(redis_server.url, decode_responses=False)
    instance = Instance(raw, Role("tracking", "in", wants=lambda i: True, make_pipeline=lambda i, c: EchoPipeline()))
    instance._publish(info.session_id, [("out", b"x")], EchoPipeline())
    assert r.ttl(bus.stream_key(info.session_id, "out")) > 0  # every stream write keeps an expiry
    bus.delete_session(r, info.session_id)
    instance._publish(info.session_id, [("out", b"late")], EchoPipeline())  # the race the gateway loses
    instance._end(info.session_id, pb.Error.INTERNAL, "late end")
    assert [k for k in r.scan_iter("mm:live:*") if k != bus.SESSIONS] == []
    r.close()
    raw.close()

"""Bridge: the gateway side of a live session, against a real Redis and a fake socket."""

from __future__ import annotations

import asyncio
import uuid

import redis.asyncio as aioredis

from magicmirror.live.wire import Limits
from magicmirror.proto_gen import live_pb2 as pb
from services.gateway.bridge import Bridge
from services.platform import bus


def _info(tenant: str) -> bus.SessionInfo:
    return bus.SessionInfo(session_id=uuid.uuid4().hex, avatar_id="a1", tenant=tenant,
                           blendshapes="/nowhere.npz", vertex_encoding=pb.VERTEX_FLOAT16,
                           translation="inline", created_ms=0)


async def _serve(url: str, tenant: str, receive, sent: list[bytes]) -> tuple[str, list[int]]:
    """Run one session to its end; returns its end reason and the tenant set's size during
    and after it."""
    r = aioredis.from_url(url)

    async def send(data: bytes) -> None:
        sent.append(data)

    bridge = Bridge(r, _info(tenant), Limits(), send, receive, no_owner_s=60.0, cleanup_s=1.0)
    try:
        assert await bridge.admit(1)
        during = await r.scard(bus.tenant_sessions_key(tenant))
        reason = await asyncio.wait_for(bridge.run(), 10)
        after = await r.scard(bus.tenant_sessions_key(tenant))
        keys = await r.exists(bus.session_key(bridge.info.session_id))
    finally:
        await r.aclose()
    return reason, [during, after, keys]


def test_a_client_close_frees_the_tenant_slot_and_the_session_keys(redis_server):
    async def receive():
        await asyncio.sleep(0.3)
        return None  # the socket closed

    reason, counts = asyncio.run(_serve(redis_server.url, "t-close", receive, []))
    assert reason == "client closed the connection"
    assert counts == [1, 0, 0]


def test_a_task_that_fails_ends_the_session_with_an_error_instead_of_hanging(redis_server):
    async def receive():
        raise RuntimeError("socket in a state nobody expected")

    sent: list[bytes] = []
    reason, counts = asyncio.run(_serve(redis_server.url, "t-crash", receive, sent))
    assert reason == "internal error: RuntimeError"
    assert counts == [1, 0, 0]
    errors = [m.error for m in map(pb.ServerMessage.FromString, sent) if m.WhichOneof("msg") == "error"]
    assert errors and errors[-1].code == pb.Error.INTERNAL and errors[-1].fatal

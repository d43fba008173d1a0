"""A live session through the real gateway, Redis and tracking service, on a real video."""

from __future__ import annotations

import time

import numpy as np
import pytest

from magicmirror.facemodel.arkit import APPLE_NAMES
from magicmirror.live.wire import decode_vertices
from magicmirror.proto_gen import live_pb2 as pb
from services.platform.avatars import AvatarState

pytestmark = pytest.mark.slow


def test_session_streams_tagged_results(live, video_frames):
    avatar = live.avatar()
    report = live.run(live.ws_url(avatar), video_frames[:90], fps=30)
    assert report.start is not None and report.start.n_vertices == 468
    assert list(report.start.blendshape_names) == list(APPLE_NAMES)
    assert report.start.max_message_bytes > 0
    # throughput is bench/live.py's business; here: results keep coming for the whole clip
    assert len(report.results) >= 10, (report.errors, live.stack.logs())
    assert report.results[-1].seq > 60
    seqs = [r.seq for r in report.results]
    assert seqs == sorted(set(seqs)) and 1 <= seqs[0] and seqs[-1] <= 90
    tracked = [r for r in report.results if not r.lost]
    assert len(tracked) >= 0.9 * len(report.results)  # the face is in every frame of this clip
    r = tracked[-1]
    assert len(r.rotation) == 9 and len(r.translation) == 3 and len(r.weights) == 52
    R = np.array(r.rotation).reshape(3, 3)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-3)
    v = decode_vertices(r.vertices, r.vertex_encoding)
    assert v.shape == (468, 3) and r.vertex_encoding == pb.VERTEX_FLOAT16
    assert 5 < np.ptp(v[:, 0]) < 30  # a face-sized mesh, cm
    assert r.timings.total_ms > 0 and r.timings.track_ms > 0 and r.timings.decode_ms > 0
    assert report.end is None or report.end.frames_received == 90


def test_malformed_and_oversized_messages_get_errors_not_a_crash(live, video_frames):
    import asyncio

    from websockets.asyncio.client import connect

    from bench.loadgen import frame_message

    async def scenario():
        url = live.ws_url(live.avatar())
        async with connect(url, max_size=2**24) as ws:
            first = pb.ServerMessage.FromString(await asyncio.wait_for(ws.recv(), 10))
            assert first.WhichOneof("msg") == "start"  # the service is ready: nothing goes stale
            replies = []
            await ws.send(b"\x08\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff")  # broken varint
            await ws.send("hello")                                          # text, not protobuf
            await ws.send(b"\x0a" + b"\x00" * 1_100_000)                    # over 1 MB
            jpeg, w, h = video_frames[0]
            await ws.send(frame_message(5, jpeg, w + 1, h))                 # size mismatch
            await ws.send(frame_message(6, b"not an image at all", w, h))
            for _ in range(10):
                msg = pb.ServerMessage.FromString(await asyncio.wait_for(ws.recv(), 10))
                replies.append(msg)
                if len([m for m in replies if m.WhichOneof("msg") == "error"]) == 5:
                    break
            # the session still works afterwards
            await ws.send(frame_message(7, jpeg, w, h))
            while True:
                msg = pb.ServerMessage.FromString(await asyncio.wait_for(ws.recv(), 10))
                if msg.WhichOneof("msg") == "result":
                    return replies, msg.result

    replies, result = asyncio.run(scenario())
    errors = [m.error for m in replies if m.WhichOneof("msg") == "error"]
    codes = sorted(e.code for e in errors)
    assert codes == sorted([pb.Error.BAD_MESSAGE, pb.Error.BAD_MESSAGE, pb.Error.TOO_LARGE,
                            pb.Error.BAD_IMAGE, pb.Error.BAD_IMAGE]), errors
    assert not any(e.fatal for e in errors)
    assert any(e.seq == 5 and "512x512" in e.message for e in errors)
    assert result.seq == 7


def test_frames_faster_than_the_service_are_dropped_and_counted(live, video_frames):
    report = live.run(live.ws_url(live.avatar()), video_frames[:240], fps=240, settle_s=4.0)
    assert report.sent == 240
    assert 0 < len(report.results) < 240
    last = report.results[-1]
    assert last.dropped > 0
    # exact accounting: every frame up to the last answered one got a result or was counted
    assert len(report.results) + last.dropped == last.seq


def test_avatar_still_building_is_refused_with_a_reason(live, video_frames):
    report = live.run(live.ws_url(live.avatar(state=AvatarState.building)), video_frames[:5],
                      wait_start_s=3)
    assert report.results == []
    assert report.errors and report.errors[0].code == pb.Error.AVATAR_NOT_READY
    assert report.errors[0].fatal and "still building" in report.errors[0].message
    assert report.close_code == 4409


def test_key_and_tenant_are_checked(live, video_frames):
    avatar = live.avatar("a")
    no_key = live.run(live.ws_url(avatar, tenant=None), video_frames[:2], wait_start_s=3)
    assert no_key.close_code == 4401 and "missing API key" in no_key.errors[0].message
    other = live.run(live.ws_url(avatar, tenant="b"), video_frames[:2], wait_start_s=3)
    assert other.close_code == 4404 and other.results == []


def test_sessions_per_tenant_are_capped(stack_factory, video_frames):
    import asyncio

    from websockets.asyncio.client import connect

    from tests.integration.live.conftest import LiveStack

    live = LiveStack(stack_factory(workers=0, MM_LIVE_MAX_SESSIONS_PER_TENANT="1"))
    live.start_tracking()
    avatar_a, avatar_b = live.avatar("a"), live.avatar("b")

    async def scenario():
        async with connect(live.ws_url(avatar_a)) as first:
            pb.ServerMessage.FromString(await asyncio.wait_for(first.recv(), 10))  # SessionStart
            second = await asyncio.to_thread(live.run, live.ws_url(avatar_a), video_frames[:3], 30,
                                             wait_start_s=3)
            other_tenant = await asyncio.to_thread(live.run, live.ws_url(avatar_b, tenant="b"),
                                                   video_frames[:3], 30, wait_start_s=10)
        deadline = time.monotonic() + 15.0  # the gateway frees the slot once it has seen the close
        while True:
            third = await asyncio.to_thread(live.run, live.ws_url(avatar_a), video_frames[:3], 30)
            if third.close_code != 4429 or time.monotonic() > deadline:
                break
            await asyncio.sleep(0.2)
        return second, other_tenant, third

    second, other_tenant, third = asyncio.run(scenario())
    assert second.close_code == 4429 and second.errors[0].code == pb.Error.TOO_MANY_SESSIONS
    assert other_tenant.start is not None and not other_tenant.errors
    assert third.start is not None and not third.errors  # the first one's slot was freed


def test_the_schema_is_served_and_documented(live):
    import httpx

    proto = httpx.get(live.stack.url("/v1/live/proto"))
    assert proto.status_code == 200 and "message ClientMessage" in proto.text
    spec = httpx.get(live.stack.url("/openapi.json")).json()
    assert "/v1/live/proto" in spec["paths"]
    assert "/v1/avatars/{avatar_id}/live" in spec["paths"]["/v1/live/proto"]["get"]["description"]


def test_frames_stay_on_the_live_bus_and_out_of_the_job_store_aof(stack_factory, video_frames):
    """With LIVE_REDIS_URL (as the launcher sets it) the session streams go to the memory-only
    Redis: the persistent one sees no frame, and its append-only file does not grow with them."""
    from tests.integration.live.conftest import LiveStack

    live = LiveStack(stack_factory(workers=0, live_redis=True))
    live.start_tracking()
    aof = live.stack.root / "data" / "redis" / "appendonly.aof"
    before = aof.stat().st_size
    frames = video_frames[:60]
    report = live.run(live.ws_url(live.avatar()), frames, fps=30)
    assert len(report.results) >= 10, (report.errors, live.stack.logs())

    def xadds(client) -> int:
        return int(client.info("commandstats").get("cmdstat_xadd", {}).get("calls", 0))

    assert xadds(live.stack.live_r) >= len(frames)
    assert xadds(live.stack.r) == 0
    sent = sum(len(jpeg) for jpeg, _, _ in frames)
    assert aof.stat().st_size - before < 0.05 * sent, (aof.stat().st_size - before, sent)
    assert not (live.stack.root / "data" / "redis-live" / "appendonly.aof").exists()

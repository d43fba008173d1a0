"""Live-session fixtures: a stack with the gateway and tracking instances, a ready builtin
avatar, and pre-encoded frames of a real talking-face video from ../shared."""

from __future__ import annotations

import asyncio

import httpx
import pytest

from bench.loadgen import encode_video, stream
from bench.testing_avatar import make_builtin_avatar
from services.platform import bus
from services.platform.avatars import AvatarState
from tests.integration.conftest import API_KEYS, TENANTS

VIDEO = "videos/liveportrait/d3.mp4"  # 512x512 @ 30 fps, woman, strong expressions


@pytest.fixture(scope="session")
def video_frames(faces_dir):
    return encode_video(faces_dir / VIDEO, n=300)


class LiveStack:
    def __init__(self, stack) -> None:
        self.stack = stack
        self.tracking = []

    def start_tracking(self, **env: str):
        proc = self.stack.start("services.tracking", **env)
        proc.wait_log("started")
        self.tracking.append(proc)
        return proc

    def avatar(self, tenant: str = "a", state: AvatarState = AvatarState.ready) -> str:
        return make_builtin_avatar(self.stack.r, self.stack.storage, TENANTS[tenant], state).avatar_id

    def ws_url(self, avatar_id: str, tenant: str | None = "a", **query: str) -> str:
        """The session's URL with a fresh one-time ticket of `tenant` (none: no credentials)."""
        q = {**({"ticket": self.ticket(tenant)} if tenant else {}), **query}
        qs = "&".join(f"{k}={v}" for k, v in q.items())
        return f"ws://127.0.0.1:{self.stack.port}/v1/avatars/{avatar_id}/live" + (f"?{qs}" if qs else "")

    def ticket(self, tenant: str = "a") -> str:
        reply = httpx.post(f"http://127.0.0.1:{self.stack.port}/v1/live/tickets",
                           headers={"X-API-Key": API_KEYS[tenant]}, timeout=10)
        reply.raise_for_status()
        return reply.json()["ticket"]

    def run(self, url: str, frames, fps: float = 30.0, **kw):
        return asyncio.run(stream(url, frames, fps, **kw))

    def owner_of_only_session(self) -> str | None:
        sids = [s.decode() if isinstance(s, bytes) else s for s in self.stack.r.smembers(bus.SESSIONS)]
        return self.stack.r.get(bus.lease_key(sids[0])) if len(sids) == 1 else None


@pytest.fixture
def live(stack_factory) -> LiveStack:
    """Redis + gateway + one tracking instance (no worker)."""
    ls = LiveStack(stack_factory(workers=0))
    ls.start_tracking()
    return ls

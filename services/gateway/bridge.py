"""The gateway's side of one live session: WebSocket messages <-> the session's Redis streams.

`Bridge.run()` runs three tasks until the client leaves or the session ends:
  - inbound: validate each client message (wire.parse_client_message), answer a bad one with a
    non-fatal Error, wrap a good one in a BusInput (gap-free index, receive time);
  - writer: XADD the controls and the newest frame (older unsent frames are dropped, counted);
  - outbound: block on the session's out stream and forward each ServerMessage verbatim;
  - watch: every `watch_s`, check a service holds the session (lease) and re-register the
    session if Redis lost it (a restart without persistence). No holder for `no_owner_s`: the
    session ends with an Error that says so.
The socket itself is abstracted as `send(bytes)` / `receive() -> bytes | str | None` so the
bridge is testable without a web server.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass

import redis.asyncio as aioredis

from magicmirror.live.wire import (
    Limits,
    WireError,
    end_message,
    error_message,
    parse_client_message,
)
from magicmirror.proto_gen import live_pb2 as pb
from services.platform import bus

log = logging.getLogger(__name__)
UNAVAILABLE = (aioredis.ConnectionError, aioredis.TimeoutError, ConnectionError, OSError)


@dataclass
class Counters:
    frames_received: int = 0
    bad_messages: int = 0
    results_sent: int = 0
    dropped: int = 0   # as the last result reported it


class Bridge:
    def __init__(self, r: aioredis.Redis, info: bus.SessionInfo, limits: Limits,
                 send: Callable[[bytes], Awaitable[None]],
                 receive: Callable[[], Awaitable[bytes | str | None]],
                 no_owner_s: float = 3.0, watch_s: float = 0.25, max_bad_in_a_row: int = 20,
                 cleanup_s: float = 2.0) -> None:
        self.r, self.info, self.limits = r, info, limits
        self.cleanup_s = cleanup_s
        self.send, self.receive = send, receive
        self.no_owner_s, self.watch_s, self.max_bad_in_a_row = no_owner_s, watch_s, max_bad_in_a_row
        self.counters = Counters()
        self.index = 0
        self.end_reason: str | None = None
        self._done = asyncio.Event()
        # Set before the tasks are cancelled: a task whose cancellation a Redis call swallowed
        # must not write again (the watch re-registering a deleted session kept its hash alive
        # and its service slot taken for good, 1 round in 20 of the TCP-reset test).
        self._closing = False
        self._failure: BaseException | None = None
        self._pending_frame: pb.BusInput | None = None
        self._pending_controls: list[pb.BusInput] = []
        self._wake_writer = asyncio.Event()

    async def admit(self, max_sessions: int) -> bool:
        """Count this session against its tenant's cap; False (and not counted) when full.
        Members whose session hash is gone (a gateway that died) are pruned before refusing."""
        key = bus.tenant_sessions_key(self.info.tenant)
        await self.r.sadd(key, self.info.session_id)
        await self.r.expire(key, bus.SESSION_TTL_S)
        members = [m.decode() if isinstance(m, bytes) else m for m in await self.r.smembers(key)]
        if len(members) <= max_sessions:
            return True
        pipe = self.r.pipeline(transaction=False)
        for sid in members:
            pipe.exists(bus.session_key(sid))
        alive = await pipe.execute()
        stale = [sid for sid, a in zip(members, alive, strict=True) if not a and sid != self.info.session_id]
        if stale:
            await self.r.srem(key, *stale)
        if len(members) - len(stale) <= max_sessions:
            return True
        await self.r.srem(key, self.info.session_id)
        return False

    async def run(self) -> str:
        """Serve the session; returns why it ended. Always removes the session's keys."""
        sid = self.info.session_id
        await self._register()
        tasks = [asyncio.create_task(c) for c in
                 (self._inbound(), self._writer(), self._outbound(), self._watch())]
        for task in tasks:
            task.add_done_callback(self._on_task_done)
        try:
            await self._done.wait()
            if self._failure is not None:
                await asyncio.wait_for(self._try_send(error_message(
                    pb.Error.INTERNAL, f"internal error: {self._failure}", fatal=True)), self.cleanup_s)
        finally:
            self._closing = True
            for task in tasks:
                task.cancel()
            # A task stuck in a cancelled Redis call must not keep the tenant's slot taken.
            await asyncio.wait(tasks, timeout=self.cleanup_s)
            try:
                await asyncio.wait_for(self._delete(), self.cleanup_s)
            except (TimeoutError, *UNAVAILABLE):
                log.warning("live session %s: Redis unavailable; its keys expire by TTL", sid)
        log.info("live session %s ended: %s", sid, self.end_reason)
        return self.end_reason or "ended"

    def _on_task_done(self, task: asyncio.Task) -> None:
        """A task that dies of a bug ends the session (said to the client) instead of leaving
        it open with no one reading the socket."""
        if task.cancelled() or task.exception() is None:
            return
        exc = task.exception()
        log.error("live session %s: %s failed", self.info.session_id, task.get_coro().__name__,
                  exc_info=exc)
        self._failure = exc
        self.finish(f"internal error: {type(exc).__name__}")

    def finish(self, reason: str) -> None:
        if self.end_reason is None:
            self.end_reason = reason
        self._done.set()

    async def end_with(self, reason: str) -> None:
        c = self.counters
        await self._try_send(end_message(reason, c.frames_received, c.results_sent, c.dropped))
        self.finish(reason)

    async def _register(self) -> None:
        key = bus.session_key(self.info.session_id)
        pipe = self.r.pipeline()
        pipe.hset(key, mapping=self.info.to_redis())
        pipe.expire(key, bus.SESSION_HEARTBEAT_TTL_S)
        pipe.sadd(bus.SESSIONS, self.info.session_id)
        await pipe.execute()

    async def _delete(self) -> None:
        sid = self.info.session_id
        pipe = self.r.pipeline()
        pipe.srem(bus.SESSIONS, sid)
        pipe.srem(bus.tenant_sessions_key(self.info.tenant), sid)
        pipe.delete(*bus.session_keys(sid))
        await pipe.execute()

    async def _try_send(self, data: bytes) -> bool:
        try:
            await self.send(data)
            return True
        except Exception:  # the client went away; nothing more to tell it
            self.finish("client disconnected")
            return False

    async def _inbound(self) -> None:
        """Read the socket as fast as messages come; hand them to _writer without waiting on
        Redis. Of frames that pile up while a write is in flight only the newest is kept (the
        skipped ones leave gaps in the index, which the owner counts as dropped), so a slow bus
        never backs frames up in the socket where no one could see how old they are."""
        bad_in_a_row = 0
        while True:
            data = await self.receive()
            if data is None:
                self.finish("client closed the connection")
                return
            received = time.time() * 1000.0
            try:
                msg = parse_client_message(data, self.limits)
            except WireError as exc:
                self.counters.bad_messages += 1
                bad_in_a_row += 1
                fatal = bad_in_a_row >= self.max_bad_in_a_row
                await self._try_send(error_message(exc.code, str(exc), seq=exc.seq, fatal=fatal))
                if fatal:
                    await self.end_with(f"{bad_in_a_row} bad messages in a row; last: {exc}")
                    return
                continue
            bad_in_a_row = 0
            self.index += 1
            entry = pb.BusInput(index=self.index, received_ts_ms=received, message=msg)
            if msg.WhichOneof("msg") == "frame":
                self.counters.frames_received += 1
                self._pending_frame = entry  # replaces an unsent older frame: dropped
            else:
                self._pending_controls.append(entry)
            self._wake_writer.set()

    async def _writer(self) -> None:
        """XADD what _inbound left: controls in order, then the newest frame. The index is spent
        even if Redis refuses the entry (it is down): the owner counts the gap as dropped."""
        stream = bus.stream_key(self.info.session_id, "in")
        while not self._closing:
            await self._wake_writer.wait()
            self._wake_writer.clear()
            if self._closing:
                return
            entries = self._pending_controls
            self._pending_controls = []
            if self._pending_frame is not None:
                entries.append(self._pending_frame)
                self._pending_frame = None
            entries.sort(key=lambda e: e.index)
            try:
                pipe = self.r.pipeline(transaction=False)
                for entry in entries:
                    pipe.xadd(stream, {bus.FIELD: entry.SerializeToString()},
                              maxlen=bus.STREAM_MAXLEN, approximate=True)
                pipe.expire(stream, bus.STREAM_TTL_S)
                await pipe.execute()
            except UNAVAILABLE:
                pass  # Redis is down: these are dropped; the watch task sees the outage

    async def _outbound(self) -> None:
        stream = bus.stream_key(self.info.session_id, "out")
        last_id: bytes | str = "0-0"
        delay = 0.05
        while True:
            try:
                entries = await bus_read(self.r, stream, last_id)
                delay = 0.05
            except UNAVAILABLE:
                await asyncio.sleep(delay)
                delay = min(delay * 2, 1.0)
                continue
            for entry_id, payload in entries:
                last_id = entry_id
                if not await self._forward(payload):
                    return

    async def _forward(self, payload: bytes) -> bool:
        msg = pb.ServerMessage.FromString(payload)
        kind = msg.WhichOneof("msg")
        if kind == "result":
            self.counters.results_sent += 1
            self.counters.dropped = msg.result.dropped
        elif kind == "start":  # the service knows the avatar; the gateway adds its limits
            msg.start.max_message_bytes = self.limits.max_message_bytes
            msg.start.max_width, msg.start.max_height = self.limits.max_width, self.limits.max_height
            payload = msg.SerializeToString()
        if not await self._try_send(payload):
            return False
        if kind == "error" and msg.error.fatal:
            await self.end_with(msg.error.message)
            return False
        return True

    async def _watch(self) -> None:
        sid = self.info.session_id
        roles = ["tracking"] + (["translation"] if self.info.translation == "service" else [])
        last_owned = {role: time.monotonic() for role in roles}
        while not self._closing:
            await asyncio.sleep(self.watch_s)
            try:
                pipe = self.r.pipeline(transaction=False)
                pipe.expire(bus.session_key(sid), bus.SESSION_HEARTBEAT_TTL_S)  # the heartbeat
                for role in roles:
                    pipe.exists(bus.lease_key(sid, role))
                exists, *held = await pipe.execute()
            except UNAVAILABLE:
                continue  # the services ride it out too; the leases tell once Redis is back
            if self._closing:
                return
            if not exists:
                await self._register()  # Redis came back empty: offer the session again
            now = time.monotonic()
            for role, h in zip(roles, held, strict=True):
                if h:
                    last_owned[role] = now
                elif now - last_owned[role] > self.no_owner_s:
                    reason = (f"no {role} service has held this session for {self.no_owner_s:.0f} s "
                              f"(the service stopped and no other instance took over); start one "
                              f"and reconnect")
                    await self._try_send(error_message(pb.Error.NO_SERVICE, reason, fatal=True))
                    await self.end_with(reason)
                    return


async def bus_read(r: aioredis.Redis, stream: str, last_id: bytes | str,
                   block_ms: int = 500) -> list[tuple[bytes, bytes]]:
    reply = await r.xread({stream: last_id}, count=bus.STREAM_MAXLEN, block=block_ms)
    if not reply:
        return []
    return [(eid, fields[bus.FIELD]) for eid, fields in reply[0][1]]

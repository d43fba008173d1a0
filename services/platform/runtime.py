"""A live service instance: finds sessions on Redis, owns some, runs one worker thread each.

The main loop (`Instance.run`) every `scan_s`: renews its leases (dropping sessions it lost),
claims unowned sessions it wants (least-loaded instance first, see ownership.LeaseTiming),
and touches a heartbeat file. A worker thread per session blocks on the session's input stream,
hands everything waiting to the session's pipeline and publishes what it returns. Redis
outages are ridden out with backoff, never a busy loop; a session whose pipeline keeps failing
ends with a fatal Error that says why.
"""

from __future__ import annotations

import logging
import os
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import redis

from magicmirror.errors import MagicMirrorError
from magicmirror.live.pipeline import SessionFailed
from magicmirror.live.wire import error_message
from magicmirror.proto_gen import live_pb2 as pb
from services.platform import bus
from services.platform.connection import UNAVAILABLE, Backoff
from services.platform.ownership import Leases, LeaseTiming

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Role:
    """What an instance does: its lease role, the stream it reads, which sessions it wants, and
    how it builds a session's pipeline (an object with handle(payloads) -> [(stream, bytes)])."""

    name: str                                       # "tracking" | "translation"
    input_stream: str                               # "in" | "tracked"
    wants: Callable[[bus.SessionInfo], bool]
    make_pipeline: Callable[[bus.SessionInfo, redis.Redis], object]


@dataclass
class Worker:
    info: bus.SessionInfo
    thread: threading.Thread
    stop: threading.Event = field(default_factory=threading.Event)


class Instance:
    def __init__(self, r: redis.Redis, role: Role, max_sessions: int = 8,
                 timing: LeaseTiming | None = None, heartbeat_file: Path | None = None,
                 instance_id: str | None = None) -> None:
        self.r, self.role, self.max_sessions = r, role, max_sessions
        self.timing = timing or LeaseTiming()
        self.id = instance_id or f"{role.name}-{os.getpid()}-{uuid.uuid4().hex[:6]}"
        self.leases = Leases(r, self.id, role.name, self.timing)
        self.heartbeat_file = heartbeat_file
        self.workers: dict[str, Worker] = {}
        self.stopping = threading.Event()
        self._first_seen: dict[str, float] = {}
        self._last_renew = 0.0

    def run(self) -> None:
        """Until stop(): scan, claim, renew. Redis down: back off, keep the workers."""
        log.info("%s started", self.id)
        backoff = Backoff(base_s=0.05, cap_s=1.0)
        while not self.stopping.is_set():
            try:
                self.step()
                backoff.reset()
                self.stopping.wait(self.timing.scan_s)
            except UNAVAILABLE as exc:
                log.warning("%s: Redis unavailable (%s); retrying", self.id, exc)
                backoff.wait()
        self.shutdown()

    def step(self) -> None:
        now = time.monotonic()
        self._reap()
        if now - self._last_renew >= self.timing.renew_s:
            self._renew()
            self._last_renew = now
        self._claim_unowned(now)
        if self.heartbeat_file is not None:
            self.heartbeat_file.touch()

    def stop(self) -> None:
        self.stopping.set()

    def shutdown(self) -> None:
        """Stop every worker and release their leases so others take over at once."""
        for sid, worker in list(self.workers.items()):
            worker.stop.set()
            worker.thread.join(2.0)
            try:
                self.leases.release(sid)
            except UNAVAILABLE:
                pass
        self.workers.clear()

    def _reap(self) -> None:
        for sid, worker in list(self.workers.items()):
            if not worker.thread.is_alive():
                del self.workers[sid]

    def _renew(self) -> None:
        held = self.leases.renew(list(self.workers))
        for sid, ours in held.items():
            if ours:
                continue
            # After a Redis restart our lease may be gone while the session is not: take it back.
            if self.r.exists(bus.session_key(sid)) and self.leases.claim(sid):
                continue
            log.info("%s: lost session %s", self.id, sid)
            self.workers[sid].stop.set()

    def _claim_unowned(self, now: float) -> None:
        if len(self.workers) >= self.max_sessions:
            return
        unowned = [sid for sid in self.leases.unowned() if sid not in self.workers]
        self._first_seen = {sid: self._first_seen.get(sid, now) for sid in unowned}
        for sid in unowned:
            # Recomputed per claim: each session taken makes this instance wait longer for the
            # next, so an idle instance's scan gets there first.
            delay = min(len(self.workers) * self.timing.stagger_s, self.timing.max_stagger_s)
            if now - self._first_seen[sid] < delay or len(self.workers) >= self.max_sessions:
                continue
            info = bus.load_session(self.r, sid)
            if info is None:  # its hash expired (the gateway that held it died): forget it
                self.r.srem(bus.SESSIONS, sid)
                continue
            if info.ended or not self.role.wants(info):
                continue
            if self.leases.claim(sid):
                self._start(info)
                return  # one claim per scan: other instances get the next one

    def _start(self, info: bus.SessionInfo) -> None:
        worker = Worker(info, threading.Thread(target=lambda: None))
        worker.thread = threading.Thread(target=self._work, args=(worker,), daemon=True,
                                         name=f"{self.role.name}-{info.session_id[:8]}")
        self.workers[info.session_id] = worker
        worker.thread.start()
        log.info("%s: took session %s (avatar %s) at %.3f", self.id, info.session_id, info.avatar_id,
                 time.time())

    def _work(self, worker: Worker) -> None:
        sid = worker.info.session_id
        t0 = time.perf_counter()
        try:
            pipeline = self.role.make_pipeline(worker.info, self.r)
        except MagicMirrorError as exc:
            code = pb.Error.AVATAR_NOT_READY if self.role.name == "tracking" else pb.Error.NO_SERVICE
            self._end(sid, code, f"the {self.role.name} service cannot serve this session: {exc}")
            return
        log.info("%s: session %s ready in %.0f ms", self.id, sid, (time.perf_counter() - t0) * 1e3)
        start = getattr(pipeline, "start_message", None)
        if start is not None:
            self._publish(sid, [start(sid, worker.info.avatar_id)], None)
        try:
            self._loop(worker, pipeline)
        except SessionFailed as exc:
            self._end(sid, pb.Error.INTERNAL, str(exc))
        except Exception as exc:  # a bug must end one session with a reason, not the instance
            log.exception("%s: session %s crashed", self.id, sid)
            self._end(sid, pb.Error.INTERNAL, f"{self.role.name} failed: {type(exc).__name__}: {exc}")

    def _loop(self, worker: Worker, pipeline) -> None:
        sid = worker.info.session_id
        stream = bus.stream_key(sid, self.role.input_stream)
        last_id: bytes | str = "0-0"  # a new owner looks at what is waiting (stale ones are dropped)
        backoff = Backoff(base_s=0.05, cap_s=1.0)
        while not worker.stop.is_set() and not self.stopping.is_set():
            try:
                entries = bus.read_waiting(self.r, stream, last_id, block_ms=100)
                backoff.reset()
            except UNAVAILABLE:
                backoff.wait()
                continue
            if not entries:
                continue
            last_id = entries[-1][0]
            outputs = pipeline.handle([payload for _, payload in entries])
            self._publish(sid, outputs, pipeline)

    def _publish(self, sid: str, outputs: list, pipeline) -> None:
        if not outputs:
            return
        checkpoint = getattr(pipeline, "checkpoint", None) if pipeline is not None else None
        try:
            if not bus.publish(self.r, sid, outputs, checkpoint() if checkpoint is not None else None):
                worker = self.workers.get(sid)
                if worker is not None:  # the gateway deleted the session: stop at once
                    worker.stop.set()
        except UNAVAILABLE:
            pass  # the result is lost with the connection; the next frame's will get through

    def _end(self, sid: str, code: int, reason: str) -> None:
        log.warning("%s: ending session %s: %s", self.id, sid, reason)
        try:
            bus.publish(self.r, sid, [("out", error_message(code, reason, fatal=True))], {"ended": reason})
        except UNAVAILABLE:
            pass

"""The worker process: claim → run the handler (heartbeats meanwhile) → publish → ack.

Crash safety comes from the queue (an unacknowledged job is reclaimed after the visibility
timeout) and from storage (artifacts appear by one rename). While Redis is down the loop waits
with exponential backoff; finishing a job retries until Redis is back, so a completed build is
never lost to an outage.
"""

from __future__ import annotations

import errno
import logging
import os
import signal
import socket
import sys
import threading
import time

import redis

from magicmirror.errors import InputError
from services.common.logging import configure_logging
from services.common.settings import WorkerSettings, worker_settings
from services.platform.avatars import AvatarStore
from services.platform.connection import UNAVAILABLE, Backoff, connect
from services.platform.jobs import JobState
from services.platform.layout import upload_prefix
from services.platform.queue import Claim, JobQueue, LeaseLost
from services.platform.storage import LocalStorage, StorageError
from services.worker.context import Handler, JobContext
from services.worker.handlers import handlers

log = logging.getLogger("services.worker")
# OS errors that mean "the artifact store cannot take the files" rather than a bug.
STORAGE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO,
                  errno.ENOTDIR}


class WorkerStopping(BaseException):
    """Raised in the running handler when the worker is asked to stop (not an Exception, so a
    handler's own error handling does not swallow it)."""


class Heartbeat(threading.Thread):
    """Resets the job's idle time every `interval_s` while a handler runs without reporting."""

    def __init__(self, queue: JobQueue, claim: Claim, interval_s: float) -> None:
        super().__init__(daemon=True, name=f"heartbeat-{claim.job.job_id[:8]}")
        self.queue, self.claim, self.interval_s = queue, claim, interval_s
        self.stopped = threading.Event()
        self.lost = False

    def run(self) -> None:
        while not self.stopped.wait(self.interval_s):
            try:
                self.queue.heartbeat(self.claim)
            except LeaseLost:
                self.lost = True
                return
            except UNAVAILABLE as exc:
                log.warning("heartbeat failed (%s)", exc)


class Worker:
    def __init__(self, settings: WorkerSettings, client: redis.Redis | None = None) -> None:
        self.settings = settings
        self.r = client or connect(settings.require_redis_url())
        self.queue = JobQueue(self.r, settings.queue_name, settings.visibility_timeout_s,
                              settings.job_retention_s)
        self.storage = LocalStorage(settings.storage_dir)
        self.avatars = AvatarStore(self.r)
        self.handlers: dict[str, Handler] = handlers()
        self.consumer = settings.consumer or f"{socket.gethostname()}-{os.getpid()}"
        self.stopping = threading.Event()
        self.running: Claim | None = None
        self.heartbeat_s = settings.heartbeat_s or settings.visibility_timeout_s / 3

    def run_forever(self) -> None:
        log.info("worker %s: queue %s, kinds %s, visibility timeout %.1f s", self.consumer,
                 self.queue.stream, sorted(self.handlers), self.settings.visibility_timeout_s)
        backoff = Backoff(base_s=0.1, cap_s=5.0)
        while not self.stopping.is_set():
            if self.settings.heartbeat_file is not None:
                self.settings.heartbeat_file.touch()
            try:
                claim = self.queue.claim(self.consumer, block_ms=self.settings.poll_block_ms)
                backoff.reset()
            except UNAVAILABLE as exc:
                delay = backoff.next_delay()
                log.warning("Redis unavailable (%s); retrying in %.2f s", exc, delay)
                self.stopping.wait(delay)
                continue
            except redis.ResponseError as exc:
                if "NOGROUP" not in str(exc):
                    raise
                self.queue._group_ready = False  # Redis came back empty: recreate the group
                continue
            if claim is not None:
                self.run_claim(claim)

    def run_claim(self, claim: Claim) -> None:
        job = claim.job
        handler = self.handlers.get(job.kind)
        ctx = JobContext(claim, self.queue, self.storage, self.avatars, self.settings)
        if handler is None:
            self._finish(lambda: self.queue.fail(claim, f"no worker handles jobs of kind {job.kind!r}", False))
            return
        log.info("job %s (%s) attempt %d%s", job.job_id, job.kind, job.attempts,
                 " (reclaimed)" if claim.reclaimed else "")
        beat = Heartbeat(self.queue, claim, self.heartbeat_s)
        beat.start()
        started = time.monotonic()
        self.running = claim
        try:
            result = handler.run(ctx)
        except WorkerStopping:
            self.running = None  # a second signal must not interrupt the hand-back
            ctx.discard_staging()
            released = self._finish(lambda: self.queue.release(claim))
            log.info("job %s given back to the queue%s", job.job_id, "" if released else " (lease already lost)")
            return
        except LeaseLost as exc:
            log.warning("job %s: %s; abandoning it", job.job_id, exc)
            ctx.discard_staging()
            return
        except Exception as exc:  # a handler failure is recorded on the job, never crashes the worker
            self._record_failure(ctx, handler, exc)
            ctx.discard_staging()
            return
        finally:
            self.running = None
            beat.stopped.set()
        if beat.lost or not self._finish(lambda: self.queue.complete(claim, result)):
            log.warning("job %s finished here but another worker owns it now", job.job_id)
            return
        if not self.settings.keep_uploads:  # the faces are personal data: kept no longer than needed
            self.storage.delete_prefix(upload_prefix(job.job_id))
        log.info("job %s done in %.2f s", job.job_id, time.monotonic() - started)

    def _record_failure(self, ctx: JobContext, handler: Handler, exc: Exception) -> None:
        retryable = not isinstance(exc, InputError)
        if isinstance(exc, InputError):
            reason = str(exc)
        elif isinstance(exc, StorageError) or (isinstance(exc, OSError) and exc.errno in STORAGE_ERRNOS):
            reason = f"storage: {exc.strerror or exc}" if not isinstance(exc, StorageError) else f"storage: {exc}"
        else:
            reason = f"{type(exc).__name__}: {exc}"
        log.log(logging.WARNING if not retryable else logging.ERROR, "job %s failed: %s",
                ctx.job.job_id, reason, exc_info=retryable)
        state = self._finish(lambda: self.queue.fail(ctx.claim, reason, retryable))
        if state is JobState.failed:
            handler.on_failed(ctx, reason)

    def request_stop(self, *_: object) -> None:
        """Signal handler: stop claiming; a running job is interrupted and given back to the queue
        at once, so another worker takes it without waiting for the visibility timeout."""
        self.stopping.set()
        if self.running is not None:
            raise WorkerStopping()

    def _finish(self, action):
        """Run a final queue update, waiting out a Redis outage with backoff."""
        backoff = Backoff(base_s=0.1, cap_s=5.0)
        while True:
            try:
                return action()
            except UNAVAILABLE as exc:
                if self.stopping.is_set():
                    log.error("stopping with a final update not recorded (%s); the job will be reclaimed", exc)
                    return None
                log.warning("Redis unavailable while finishing (%s)", exc)
                backoff.wait()


def main() -> int:
    settings = worker_settings()
    try:
        settings.require_redis_url()
    except RuntimeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    configure_logging("worker", settings.log_level)
    worker = Worker(settings)
    signal.signal(signal.SIGTERM, worker.request_stop)
    signal.signal(signal.SIGINT, worker.request_stop)
    removed = worker.storage.sweep_staging(older_than_s=max(3600.0, 4 * settings.visibility_timeout_s))
    if removed:
        log.info("removed %d stale staging entries", removed)
    try:
        pruned = worker.queue.prune_consumers()
        if pruned:
            log.info("forgot %d idle consumers of stopped workers", len(pruned))
    except UNAVAILABLE:
        pass  # Redis not up yet: the loop below waits for it
    worker.run_forever()
    log.info("worker %s stopped", worker.consumer)
    return 0

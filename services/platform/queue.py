"""A job queue on a Redis stream with a consumer group: claim, heartbeat, ack only when done.

- `enqueue` writes the job hash and appends its id to the stream `mm:queue:<name>`.
- `claim` first takes over an entry another consumer left pending for longer than the
  visibility timeout (XAUTOCLAIM: that worker crashed), else reads a new one (XREADGROUP).
  Each claim counts an attempt and records the claiming consumer as the job's owner (its lease).
- A running worker calls `heartbeat` (resets the entry's idle time with XCLAIM JUSTID), so only
  a dead worker's job is ever reclaimed, however long a job runs.
- `complete` / `fail` check the lease first (a worker that was presumed dead cannot finish a job
  someone else now owns), then update state and XACK in one transaction.
- Retry policy: a failure is retried until `max_attempts`; an InputError-like failure
  (`retryable=False`) and the last attempt go to `failed`, and the id goes to the dead-letter
  stream `mm:queue:<name>:dead` with the reason.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass

import redis

from services.platform.jobs import Job, JobState, JobStore, job_key
from services.platform.keys import queue_key

log = logging.getLogger(__name__)
GROUP = "workers"


class LeaseLost(RuntimeError):
    """This consumer no longer owns the job (it was reclaimed after a stall); stop working on it."""


@dataclass
class Claim:
    """A claimed stream entry and the job it carries."""

    entry_id: str
    job: Job
    consumer: str
    reclaimed: bool


class JobQueue:
    def __init__(self, client: redis.Redis, name: str = "static",
                 visibility_timeout_s: float = 30.0, retention_s: int | None = None) -> None:
        self.r = client
        self.retention_s = retention_s  # finished jobs and their events expire after this
        self.name = name
        self.stream = queue_key(name)
        self.dead_letter = f"{self.stream}:dead"
        self.visibility_timeout_ms = int(visibility_timeout_s * 1000)
        self.jobs = JobStore(client)
        self._group_ready = False

    def ensure_group(self) -> None:
        if self._group_ready:
            return
        try:
            # id 0: entries enqueued before any worker existed are delivered too.
            self.r.xgroup_create(self.stream, GROUP, id="0", mkstream=True)
        except redis.ResponseError as exc:
            if "BUSYGROUP" not in str(exc):
                raise
        self._group_ready = True

    def enqueue(self, job: Job) -> Job:
        self.ensure_group()
        job.queue = self.name
        job.state, job.stage, job.owner = JobState.queued, "queued", None
        pipe = self.r.pipeline(transaction=True)
        self.jobs.save(job, pipe)
        pipe.xadd(self.stream, {"job_id": job.job_id})
        pipe.execute()
        return job

    def depth(self) -> dict[str, int]:
        """Entries not yet delivered (`lag`) and delivered but unacknowledged (`pending`)."""
        self.ensure_group()
        groups = {g["name"]: g for g in self.r.xinfo_groups(self.stream)}
        group = groups.get(GROUP, {})
        lag = group.get("lag")
        if lag is None:  # Redis < 7 has no lag field: count entries after the last delivered id
            last = group.get("last-delivered-id", "0-0")
            lag = len(self.r.xrange(self.stream, min=f"({last}", max="+", count=10_000))
        return {"lag": int(lag or 0), "pending": int(group.get("pending", 0)),
                "dead": int(self.r.xlen(self.dead_letter))}

    def prune_consumers(self, idle_s: float = 3600.0) -> list[str]:
        """Forget consumers (old worker processes) idle for idle_s with nothing pending."""
        self.ensure_group()
        gone = []
        for consumer in self.r.xinfo_consumers(self.stream, GROUP):
            if consumer["pending"] == 0 and consumer["idle"] > idle_s * 1000:
                self.r.xgroup_delconsumer(self.stream, GROUP, consumer["name"])
                gone.append(consumer["name"])
        return gone

    # -- claiming -----------------------------------------------------------------------------

    def claim(self, consumer: str, block_ms: int = 1000) -> Claim | None:
        """The next job for `consumer` (a crashed worker's first), or None after block_ms."""
        self.ensure_group()
        entry, reclaimed = self._take_abandoned(consumer), True
        if entry is None:
            reply = self.r.xreadgroup(GROUP, consumer, {self.stream: ">"}, count=1, block=block_ms)
            entries = reply[0][1] if reply else []
            entry, reclaimed = (entries[0] if entries else None), False
        if entry is None:
            return None
        entry_id, fields = entry
        return self._start(entry_id, (fields or {}).get("job_id"), consumer, reclaimed)

    def _take_abandoned(self, consumer: str) -> tuple[str, dict[str, str] | None] | None:
        reply = self.r.xautoclaim(self.stream, GROUP, consumer, self.visibility_timeout_ms,
                                  start_id="0-0", count=1)
        entries = reply[1] if reply and len(reply) > 1 else []
        for entry_id, fields in entries:
            if not fields:  # trimmed or deleted from the stream while pending
                self.r.xack(self.stream, GROUP, entry_id)
                continue
            log.warning("reclaimed %s (job %s) from a consumer idle for > %d ms",
                        entry_id, fields.get("job_id"), self.visibility_timeout_ms)
            return entry_id, fields
        return None

    def _start(self, entry_id: str, job_id: str | None, consumer: str, reclaimed: bool) -> Claim | None:
        job = self.jobs.get(job_id) if job_id else None
        if job is None or job.state.finished:
            # Deleted meanwhile, or finished by a worker that died before its ack: nothing to do.
            self.r.xack(self.stream, GROUP, entry_id)
            return None
        job.attempts += 1
        if job.attempts > job.max_attempts:
            reason = job.error or "the worker stopped unexpectedly"
            self._bury(entry_id, job, f"gave up after {job.max_attempts} attempts: {reason}")
            return None
        job.state, job.owner = JobState.running, consumer
        job.started_at = job.started_at or time.time()
        job.stage = "started" if job.attempts == 1 else f"restarted (attempt {job.attempts})"
        self.jobs.save(job)
        return Claim(entry_id, job, consumer, reclaimed)

    # -- while running ------------------------------------------------------------------------

    def heartbeat(self, claim: Claim) -> None:
        """Tell the group this consumer is alive; raises LeaseLost if another one took the job."""
        owner = self.r.hget(job_key(claim.job.job_id), "owner")
        if owner != claim.consumer:
            raise LeaseLost(f"job {claim.job.job_id} is now owned by {owner!r}")
        self.r.xclaim(self.stream, GROUP, claim.consumer, 0, [claim.entry_id], justid=True)

    def progress(self, claim: Claim, stage: str, progress: float) -> None:
        self.heartbeat(claim)
        claim.job.stage, claim.job.progress = stage, float(min(max(progress, 0.0), 1.0))
        self.jobs.save(claim.job)

    # -- finishing ----------------------------------------------------------------------------

    def complete(self, claim: Claim, result: dict | None = None) -> bool:
        """Mark done and ack, if this consumer still owns the job. False when it lost the lease."""
        job = claim.job
        job.state, job.stage, job.progress, job.error = JobState.done, "done", 1.0, None
        job.finished_at = time.time()
        job.result = dict(result or {})
        return self._finish(claim, extra=None)

    def fail(self, claim: Claim, error: str, retryable: bool = True) -> JobState:
        """Record `error`; requeue (state queued) if attempts remain and it is retryable, else fail."""
        job = claim.job
        job.error = error
        if retryable and job.attempts < job.max_attempts:
            job.state, job.stage, job.owner = JobState.queued, "waiting to retry", None
            self._finish(claim, extra=("requeue", job.job_id))
            return JobState.queued
        job.state, job.stage, job.finished_at = JobState.failed, "failed", time.time()
        self._finish(claim, extra=("dead", json.dumps({"job_id": job.job_id, "error": error})))
        return JobState.failed

    def release(self, claim: Claim, reason: str = "worker stopped") -> bool:
        """Give the job back unfinished (a worker shutting down): queued again at once, and the
        attempt does not count against max_attempts."""
        job = claim.job
        job.state, job.stage, job.owner = JobState.queued, f"waiting ({reason})", None
        job.attempts = max(job.attempts - 1, 0)
        return self._finish(claim, extra=("requeue", job.job_id))

    def _finish(self, claim: Claim, extra: tuple[str, str] | None) -> bool:
        key = job_key(claim.job.job_id)
        with self.r.pipeline(transaction=True) as pipe:
            try:
                pipe.watch(key)
                if pipe.hget(key, "owner") != claim.consumer:
                    log.warning("job %s: lease lost before finishing; not recording", claim.job.job_id)
                    return False
                pipe.multi()
                self.jobs.save(claim.job, pipe)
                if self.retention_s and claim.job.state.finished:
                    self.jobs.expire(claim.job.job_id, self.retention_s, pipe)
                pipe.xack(self.stream, GROUP, claim.entry_id)
                if extra and extra[0] == "requeue":
                    pipe.xadd(self.stream, {"job_id": extra[1]})
                elif extra and extra[0] == "dead":
                    pipe.xadd(self.dead_letter, {"job": extra[1], "at": str(time.time())})
                pipe.execute()
                return True
            except redis.WatchError:
                return False

    def _bury(self, entry_id: str, job: Job, reason: str) -> None:
        job.state, job.stage, job.error, job.owner = JobState.failed, "failed", reason, None
        job.finished_at = time.time()
        job.attempts = job.max_attempts
        pipe = self.r.pipeline(transaction=True)
        self.jobs.save(job, pipe)
        pipe.xack(self.stream, GROUP, entry_id)
        pipe.xadd(self.dead_letter, {"job": json.dumps({"job_id": job.job_id, "error": reason}),
                                     "at": str(time.time())})
        pipe.execute()

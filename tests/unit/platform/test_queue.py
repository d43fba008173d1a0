"""The Redis Streams job queue: claim, ack on completion, reclaim after a crash, retries, dead letter."""

from __future__ import annotations

import time

import pytest

from services.platform.jobs import Job, JobState
from services.platform.queue import JobQueue, LeaseLost


def _job(**kw) -> Job:
    return Job(kind="canary", tenant="t1", args={"steps": 2}, **kw)


def test_claim_complete_acks_and_records_done(r):
    q = JobQueue(r, "q1")
    job = q.enqueue(_job())
    assert q.depth()["lag"] == 1
    claim = q.claim("w1", block_ms=100)
    assert claim is not None and claim.job.job_id == job.job_id and not claim.reclaimed
    assert q.jobs.get(job.job_id).state is JobState.running
    assert q.depth()["pending"] == 1
    q.progress(claim, "working", 0.5)
    assert q.jobs.get(job.job_id).progress == 0.5
    assert q.complete(claim, {"assets": ["a.txt"]})
    stored = q.jobs.get(job.job_id)
    assert (stored.state, stored.attempts, stored.result["assets"]) == (JobState.done, 1, ["a.txt"])
    assert stored.created_at <= stored.started_at <= stored.finished_at
    assert q.depth() == {"lag": 0, "pending": 0, "dead": 0}
    assert q.claim("w1", block_ms=50) is None


def test_events_replay_every_state_change_in_order(r):
    q = JobQueue(r, "q2")
    job = q.enqueue(_job())
    claim = q.claim("w1", block_ms=100)
    q.progress(claim, "half", 0.5)
    q.complete(claim)
    events = q.jobs.events(job.job_id)
    states = [e["state"] for _, e in events]
    assert states == ["queued", "running", "running", "done"]
    assert [e["progress"] for _, e in events] == [0.0, 0.0, 0.5, 1.0]
    after = q.jobs.events(job.job_id, last_id=events[1][0])
    assert [e["state"] for _, e in after] == ["running", "done"]


def test_pending_job_of_a_silent_consumer_is_reclaimed_after_the_timeout(r):
    q = JobQueue(r, "q3", visibility_timeout_s=0.3)
    job = q.enqueue(_job())
    first = q.claim("dead-worker", block_ms=100)
    assert first is not None
    assert q.claim("w2", block_ms=50) is None  # not yet idle long enough
    time.sleep(0.4)
    second = q.claim("w2", block_ms=50)
    assert second is not None and second.reclaimed and second.job.job_id == job.job_id
    assert second.job.attempts == 2
    with pytest.raises(LeaseLost):
        q.heartbeat(first)
    assert not q.complete(first)  # the presumed-dead worker cannot finish it
    assert q.complete(second)
    assert q.jobs.get(job.job_id).state is JobState.done


def test_heartbeat_keeps_a_long_job_from_being_reclaimed(r):
    q = JobQueue(r, "q4", visibility_timeout_s=0.3)
    q.enqueue(_job())
    claim = q.claim("w1", block_ms=100)
    for _ in range(4):
        time.sleep(0.15)
        q.heartbeat(claim)
        assert q.claim("w2", block_ms=10) is None
    assert q.complete(claim)


def test_retryable_failure_requeues_until_max_attempts_then_dead_letters(r):
    q = JobQueue(r, "q5")
    job = q.enqueue(_job(max_attempts=2))
    claim = q.claim("w1", block_ms=100)
    assert q.fail(claim, "boom 1") is JobState.queued
    assert q.jobs.get(job.job_id).state is JobState.queued
    claim = q.claim("w1", block_ms=100)
    assert claim.job.attempts == 2
    assert q.fail(claim, "boom 2") is JobState.failed
    stored = q.jobs.get(job.job_id)
    assert (stored.state, stored.error) == (JobState.failed, "boom 2")
    assert q.depth() == {"lag": 0, "pending": 0, "dead": 1}


def test_input_errors_fail_at_once(r):
    q = JobQueue(r, "q6")
    job = q.enqueue(_job(max_attempts=3))
    claim = q.claim("w1", block_ms=100)
    assert q.fail(claim, "photo 2: not an image", retryable=False) is JobState.failed
    assert q.jobs.get(job.job_id).attempts == 1


def test_a_job_that_keeps_crashing_its_worker_is_buried(r):
    q = JobQueue(r, "q7", visibility_timeout_s=0.05)
    job = q.enqueue(_job(max_attempts=2))
    for n in range(2):
        assert q.claim(f"w{n}", block_ms=100) is not None
        time.sleep(0.1)
    assert q.claim("w9", block_ms=50) is None
    stored = q.jobs.get(job.job_id)
    assert stored.state is JobState.failed and "gave up after 2 attempts" in stored.error
    assert q.depth()["dead"] == 1 and q.depth()["pending"] == 0


def test_deleted_job_is_acked_and_skipped(r):
    q = JobQueue(r, "q8")
    job = q.enqueue(_job())
    q.jobs.delete(job.job_id)
    assert q.claim("w1", block_ms=100) is None
    assert q.depth()["pending"] == 0


def test_queued_jobs_survive_a_redis_restart(tmp_path):
    from services.platform.connection import connect
    from services.platform.redis_server import EmbeddedRedis

    server = EmbeddedRedis(tmp_path / "redis").start()
    q = JobQueue(connect(server.url), "q9")
    ids = [q.enqueue(_job()).job_id for _ in range(3)]
    server.stop()
    server.start()
    q = JobQueue(connect(server.url), "q9")
    claimed = [q.claim("w1", block_ms=100).job.job_id for _ in range(3)]
    server.stop()
    assert claimed == ids


def test_finished_jobs_expire_after_the_retention(r):
    q = JobQueue(r, "q10", retention_s=100)
    job = q.enqueue(_job())
    claim = q.claim("w1", block_ms=100)
    assert r.ttl(f"mm:job:{job.job_id}") == -1  # running jobs never expire
    q.complete(claim)
    assert 0 < r.ttl(f"mm:job:{job.job_id}") <= 100 and 0 < r.ttl(f"mm:job:{job.job_id}:events") <= 100


def test_idle_consumers_without_pending_entries_are_pruned(r):
    q = JobQueue(r, "q11", visibility_timeout_s=60)
    q.enqueue(_job())
    q.enqueue(_job())
    assert q.claim("busy", block_ms=100) is not None
    q.complete(q.claim("idle", block_ms=100))
    time.sleep(0.05)
    assert q.prune_consumers(idle_s=0.01) == ["idle"]
    assert [c["name"] for c in r.xinfo_consumers(q.stream, "workers")] == ["busy"]


def test_release_requeues_without_spending_an_attempt(r):
    q = JobQueue(r, "q12")
    job = q.enqueue(_job(max_attempts=1))
    claim = q.claim("w1", block_ms=100)
    assert q.release(claim)
    stored = q.jobs.get(job.job_id)
    assert (stored.state, stored.attempts, stored.owner) == (JobState.queued, 0, None)
    again = q.claim("w2", block_ms=100)
    assert again is not None and again.job.attempts == 1  # still allowed its one attempt
    assert q.complete(again) and q.depth() == {"lag": 0, "pending": 0, "dead": 0}

"""The job machinery with real processes: a worker crash mid-job, a Redis restart, no busy loops.

Uses the canary job kind (timed steps writing deterministic artifacts) so each test runs in
seconds; the same code path carries avatar builds.
"""

from __future__ import annotations

import json
import os
import time

import httpx

from services.platform.jobs import Job, JobState
from services.platform.queue import JobQueue
from services.worker.handlers.canary import canary_payload, canary_prefix

TENANT_A = "tenant-a"


def enqueue_canary(stack, steps: int = 3, step_s: float = 0.1, tenant: str = TENANT_A) -> Job:
    queue = JobQueue(stack.r, "static")
    return queue.enqueue(Job(kind="canary", tenant=tenant, args={"steps": steps, "step_s": step_s}))


def wait_state(stack, job_id: str, states: set[str], timeout_s: float = 30.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        fields = stack.r.hgetall(f"mm:job:{job_id}")
        if fields.get("state") in states:
            return fields
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} not in {states} after {timeout_s} s: {fields}\n{stack.logs()}")


def assert_canary_intact(stack, job_id: str, steps: int, idle: bool = True) -> None:
    prefix = canary_prefix(job_id)
    manifest = json.loads(stack.storage.get_bytes(f"{prefix}/manifest.json"))
    assert manifest["steps"] == steps
    for step, name in enumerate(manifest["files"]):
        assert stack.storage.get_bytes(f"{prefix}/{name}") == canary_payload(job_id, step)
    if idle:  # with nothing running, nothing temporary may remain
        assert stack.storage.staging_entries() == [], "temporary files left behind"


def cpu_seconds(pid: int) -> float:
    fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def test_job_runs_to_done_and_streams_progress_events(stack):
    job = enqueue_canary(stack, steps=4, step_s=0.1)
    with stack.client("a") as client:
        states, progress = [], []
        with client.stream("GET", f"/v1/jobs/{job.job_id}/events") as events:
            assert events.headers["content-type"].startswith("text/event-stream")
            for line in events.iter_lines():
                if line.startswith("data: "):
                    view = json.loads(line[6:])
                    states.append(view["state"])
                    progress.append(view["progress"])
        assert states[0] == "queued" and states[-1] == "done" and "running" in states
        assert progress == sorted(progress) and progress[-1] == 1.0
        assert len([s for s in states if s == "running"]) >= 4  # one event per step at least
        view = client.get(f"/v1/jobs/{job.job_id}").json()
        assert view["state"] == "done" and view["attempts"] == 1
        assert "manifest.json" in view["assets"]
        got = client.get(f"/v1/jobs/{job.job_id}/assets/step_002.bin")
        assert got.status_code == 200 and got.content == canary_payload(job.job_id, 2)
        assert client.get(f"/v1/jobs/{job.job_id}/assets/nope.bin").status_code == 404
    with stack.client("b") as other:
        assert other.get(f"/v1/jobs/{job.job_id}").status_code == 404
        assert other.get(f"/v1/jobs/{job.job_id}/events").status_code == 404
    assert httpx.get(stack.url(f"/v1/jobs/{job.job_id}")).status_code == 401
    assert_canary_intact(stack, job.job_id, 4)


def test_worker_killed_mid_job_job_completes_on_a_new_worker(stack_factory):
    stack = stack_factory(gateway=False, workers=0)
    first = stack.start_worker()
    job = enqueue_canary(stack, steps=6, step_s=0.3)
    deadline = time.monotonic() + 20
    while stack.r.hget(f"mm:job:{job.job_id}", "stage") not in ("step 3/6", "step 4/6"):
        assert time.monotonic() < deadline, stack.logs()
        time.sleep(0.02)
    first.kill()
    assert stack.storage.staging_entries(), "the crashed attempt should have left a staging folder"
    assert stack.r.hget(f"mm:job:{job.job_id}", "state") == "running"
    stack.start_worker()
    done = wait_state(stack, job.job_id, {"done", "failed"})
    assert done["state"] == "done", done
    assert int(done["attempts"]) == 2
    assert_canary_intact(stack, job.job_id, 6)
    states = [json.loads(f["data"])["state"] for _, f in stack.r.xrange(f"mm:job:{job.job_id}:events")]
    assert states.count("done") == 1  # completed exactly once
    assert JobQueue(stack.r, "static").depth() == {"lag": 0, "pending": 0, "dead": 0}


def test_queued_jobs_survive_a_redis_restart_and_the_worker_reconnects_without_spinning(stack_factory):
    stack = stack_factory(gateway=True, workers=1)
    worker = stack.processes[-1]
    stack.redis.stop()
    # While Redis is down the worker backs off: little CPU time, and it stays alive.
    before = cpu_seconds(worker.pid)
    time.sleep(3.0)
    assert cpu_seconds(worker.pid) - before < 0.3
    assert worker.alive()
    assert httpx.get(stack.url("/readyz")).status_code == 503
    stack.redis.start()
    stack.r = type(stack.r).from_url(stack.redis.url, decode_responses=True)
    # Jobs queued now, and a restart later, are kept by the AOF.
    worker.stop()
    jobs = [enqueue_canary(stack, steps=2, step_s=0.05) for _ in range(3)]
    stack.redis.stop()
    stack.redis.start()
    assert JobQueue(stack.r, "static").depth()["lag"] == 3
    stack.start_worker()
    for job in jobs:
        assert wait_state(stack, job.job_id, {"done", "failed"})["state"] == "done"
    deadline = time.monotonic() + 10
    while httpx.get(stack.url("/readyz")).status_code != 200:
        assert time.monotonic() < deadline, "gateway did not reconnect to Redis"
        time.sleep(0.2)


def test_a_job_of_an_unknown_kind_fails_with_its_reason(stack_factory):
    stack = stack_factory(gateway=False)
    job = JobQueue(stack.r, "static").enqueue(Job(kind="no-such-kind", tenant=TENANT_A))
    failed = wait_state(stack, job.job_id, {"done", "failed"}, timeout_s=10)
    assert failed["state"] == JobState.failed and "no-such-kind" in failed["error"]


def test_two_workers_share_the_queue_and_no_job_runs_twice(stack_factory):
    stack = stack_factory(gateway=False, workers=2)
    jobs = [enqueue_canary(stack, steps=2, step_s=0.15) for _ in range(8)]
    owners = set()
    for job in jobs:
        done = wait_state(stack, job.job_id, {"done", "failed"})
        assert done["state"] == "done" and int(done["attempts"]) == 1
        owners.add(done["owner"])
        events = [json.loads(f["data"])["state"] for _, f in stack.r.xrange(f"mm:job:{job.job_id}:events")]
        assert events.count("running") >= 1 and events.count("done") == 1
        assert_canary_intact(stack, job.job_id, 2, idle=False)
    assert stack.storage.staging_entries() == []
    assert len(owners) == 2, f"one worker did everything: {owners}"


def test_a_redis_restart_in_the_middle_of_a_job_does_not_lose_it(stack_factory):
    stack = stack_factory(gateway=True, workers=1)
    job = enqueue_canary(stack, steps=8, step_s=0.3)
    deadline = time.monotonic() + 20
    while stack.r.hget(f"mm:job:{job.job_id}", "stage") != "step 2/8":
        assert time.monotonic() < deadline, stack.logs()
        time.sleep(0.02)
    stack.redis.stop()
    reply = httpx.get(stack.url(f"/v1/jobs/{job.job_id}"), headers=stack.headers("a"))
    assert reply.status_code == 503 and reply.headers["Retry-After"] == "2"
    assert "try again" in reply.json()["detail"]
    time.sleep(1.5)
    stack.redis.start()
    done = wait_state(stack, job.job_id, {"done", "failed"})
    assert done["state"] == "done", done
    assert_canary_intact(stack, job.job_id, 8)
    with stack.client("a") as client:
        assert client.get(f"/v1/jobs/{job.job_id}").json()["state"] == "done"


def test_many_open_event_streams_do_not_starve_other_requests(stack_factory):
    import asyncio

    stack = stack_factory(gateway=True, workers=0)
    jobs = [enqueue_canary(stack) for _ in range(60)]  # queued, no worker: streams stay open

    async def run() -> float:
        async with httpx.AsyncClient(base_url=stack.url(), headers=stack.headers("a"),
                                     timeout=30) as client:
            async def follow(job_id: str) -> None:
                async with client.stream("GET", f"/v1/jobs/{job_id}/events") as response:
                    async for _ in response.aiter_lines():
                        pass

            tasks = [asyncio.create_task(follow(j.job_id)) for j in jobs]
            await asyncio.sleep(2.0)  # all 60 streams connected and waiting
            started = time.perf_counter()
            reply = await client.get(f"/v1/jobs/{jobs[0].job_id}")
            elapsed = time.perf_counter() - started
            assert reply.status_code == 200 and reply.json()["state"] == "queued"
            for task in tasks:
                task.cancel()
            return elapsed

    assert asyncio.run(run()) < 2.0


def test_a_stopped_worker_gives_its_job_back_at_once(stack_factory):
    stack = stack_factory(gateway=False, workers=1)
    first = stack.processes[-1]
    job = enqueue_canary(stack, steps=10, step_s=0.3)
    deadline = time.monotonic() + 20
    while stack.r.hget(f"mm:job:{job.job_id}", "stage") != "step 3/10":
        assert time.monotonic() < deadline, stack.logs()
        time.sleep(0.02)
    stopped_at = time.monotonic()
    assert first.stop(timeout_s=5) == 0
    assert time.monotonic() - stopped_at < 3.0  # did not run the job to its end
    fields = stack.r.hgetall(f"mm:job:{job.job_id}")
    assert fields["state"] == "queued" and fields["attempts"] == "0", fields
    assert stack.storage.staging_entries() == []
    stack.start_worker()
    done = wait_state(stack, job.job_id, {"done", "failed"})
    assert done["state"] == "done" and done["attempts"] == "1"
    assert_canary_intact(stack, job.job_id, 10)

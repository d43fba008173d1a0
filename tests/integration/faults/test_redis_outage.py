"""Redis down and back, with the real gateway, worker and tracking processes.

Beyond tests/integration/test_queue_faults.py (worker CPU over a clean stop, canary jobs): every
long-running service is watched during the outage (CPU time, and how often the worker retries:
exponential backoff, not a fixed-interval loop); requests during the outage get a quick 503 with
Retry-After, never a 500 or a hang; and Redis is SIGKILLed (a crash, AOF fsync every second, not
a clean save) with a real avatar upload queued, which a worker started afterwards builds.
"""

from __future__ import annotations

import time

import httpx
import pytest

from services.platform.jobs import Job
from services.platform.queue import JobQueue
from tests.integration.faults.helpers import cpu_seconds, small_photos, upload_avatar, wait_state

OUTAGE_S = 6.0
# Idle services waiting for Redis: a few retries a second at most. A loop that retried every
# poll interval (0.2 s here) or spun would use far more.
MAX_CPU_S = 0.25
# Backoff 0.1 s doubling to 5 s (jittered down to half) fits at most ~8 tries in 6 s.
MAX_RETRIES_IN_OUTAGE = 12


def reconnect(stack) -> None:
    stack.r = type(stack.r).from_url(stack.redis.url, decode_responses=True)


def unavailable_lines(proc) -> int:
    return proc.log(tail=10_000_000).count("Redis unavailable (")


def wait_ready(stack, timeout_s: float = 15.0) -> float:
    t0 = time.monotonic()
    while httpx.get(stack.url("/readyz"), timeout=2).status_code != 200:
        assert time.monotonic() - t0 < timeout_s, f"gateway not ready again\n{stack.logs()}"
        time.sleep(0.1)
    return time.monotonic() - t0


@pytest.mark.slow
def test_services_back_off_while_redis_is_down_and_queued_work_survives_a_crash(
        stack_factory, faces_dir):
    photos = small_photos(faces_dir)
    stack = stack_factory(workers=0)
    gateway = stack.processes[0]
    tracking = stack.start("services.tracking")
    tracking.wait_log("started", timeout_s=60)
    worker = stack.start_worker()
    services = {"gateway": gateway, "worker": worker, "tracking": tracking}

    # 1. A clean stop: everything stays up, idle, and retries with backoff.
    retries_before = unavailable_lines(worker)
    stack.redis.stop()
    time.sleep(0.5)  # let each service notice
    cpu = {name: cpu_seconds(p.pid) for name, p in services.items()}
    time.sleep(OUTAGE_S)
    used = {name: round(cpu_seconds(p.pid) - cpu[name], 3) for name, p in services.items()}
    retries = unavailable_lines(worker) - retries_before
    assert all(p.alive() for p in services.values()), stack.logs()
    assert max(used.values()) < MAX_CPU_S, f"CPU seconds during a {OUTAGE_S} s outage: {used}"
    assert 1 <= retries <= MAX_RETRIES_IN_OUTAGE, f"{retries} retries in {OUTAGE_S} s"
    with stack.client("a", timeout=10) as client:
        for path in ("/v1/avatars", "/v1/jobs/some-job"):
            t0 = time.monotonic()
            reply = client.get(path)
            assert reply.status_code == 503 and reply.headers.get("Retry-After"), reply.text
            assert "try again" in reply.json()["detail"]
            assert time.monotonic() - t0 < 5.0, "a request hung while Redis was down"
    assert httpx.get(stack.url("/readyz"), timeout=5).status_code == 503
    stack.redis.start()
    reconnect(stack)
    ready_after_s = wait_ready(stack)
    probe = JobQueue(stack.r, "static").enqueue(Job(kind="canary", tenant="tenant-a",
                                                    args={"steps": 1, "step_s": 0.0}))
    assert wait_state(stack, probe.job_id, {"done", "failed"}, 30)["state"] == "done"

    # 2. A crash with work queued and no worker running: the AOF keeps it.
    worker.stop()
    with stack.client("a", timeout=60) as client:
        ids = upload_avatar(client, photos)
    canaries = [JobQueue(stack.r, "static").enqueue(
        Job(kind="canary", tenant="tenant-a", args={"steps": 2, "step_s": 0.05})) for _ in range(3)]
    time.sleep(1.5)  # appendfsync everysec: what was acknowledged a second ago is on disk
    stack.redis.kill()
    time.sleep(2.0)
    assert gateway.alive() and tracking.alive()
    stack.redis.start()
    reconnect(stack)
    assert JobQueue(stack.r, "static").depth()["lag"] == 4
    wait_ready(stack)
    stack.start_worker()
    for job in canaries:
        assert wait_state(stack, job.job_id, {"done", "failed"}, 60)["state"] == "done"
    done = wait_state(stack, ids["job_id"], {"done", "failed"}, timeout_s=240)
    assert done["state"] == "done" and int(done["attempts"]) == 1, done
    with stack.client("a") as client:
        avatar = client.get(f"/v1/avatars/{ids['avatar_id']}").json()
        assert avatar["state"] == "ready" and "regular.glb" in avatar["assets"]
        assert client.get(f"/v1/avatars/{ids['avatar_id']}/assets/regular.glb").content[:4] == b"glTF"
    assert tracking.alive()
    print(f"outage CPU s {used}, worker retries {retries}, gateway ready {ready_after_s:.2f} s after restart")

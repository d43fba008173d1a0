"""Storage that cannot take the files: the job fails with a reason that says so, the upload is
refused with 507, and no partial or corrupt avatar is ever listed or served.

The tests run as root here, so a read-only folder would not stop a write: the store is made
unwritable where it matters by putting a plain file where a folder must go (creating the folder
fails), and a full disk is injected at the OS call (ENOSPC from os.replace or a write),
which is what a full filesystem returns. Last, the one crash window the SIGKILL test in
test_worker_killed_each_stage.py cannot time (published, not yet acked), forced in process.
"""

from __future__ import annotations

import errno
import os
import time
from pathlib import Path

import pytest

import services.platform.storage as storage_module
from services.common.settings import WorkerSettings
from services.platform.jobs import Job
from services.platform.queue import JobQueue
from services.worker.main import Worker
from tests.integration.faults.helpers import (
    job_events,
    small_photos,
    stray_files,
    upload_avatar,
    wait_state,
)


@pytest.mark.slow
def test_unwritable_avatar_store_fails_the_build_with_its_reason_and_serves_nothing(
        stack_factory, faces_dir):
    photos = small_photos(faces_dir)
    stack = stack_factory(workers=0, MM_MAX_ATTEMPTS="1")
    store = stack.root / "data" / "store"
    (store / "avatars").write_bytes(b"")  # the avatars folder cannot be created
    with stack.client("a", timeout=60) as client:
        ids = upload_avatar(client, photos)
        stack.start_worker()
        failed = wait_state(stack, ids["job_id"], {"done", "failed"}, timeout_s=240)
        assert failed["state"] == "failed", failed
        assert failed["error"].startswith(f"storage: cannot publish avatars/{ids['avatar_id']}: "), \
            failed["error"]
        # The worker marks the avatar failed just after the job (the queue decides first whether the
        # job is retried): the two records meet within moments, not at one instant.
        deadline, avatar = time.monotonic() + 10, {}
        while time.monotonic() < deadline:
            avatar = client.get(f"/v1/avatars/{ids['avatar_id']}").json()
            if avatar["state"] != "building":
                break
            time.sleep(0.05)
        assert avatar["state"] == "failed" and avatar["assets"] == []
        assert "storage" in avatar["error"]
        assert client.get(f"/v1/avatars/{ids['avatar_id']}/assets/regular.glb").status_code == 404
        job = client.get(f"/v1/jobs/{ids['job_id']}").json()
        assert job["state"] == "failed" and job["error"] == failed["error"]
        states = [e["state"] for e in job_events(stack, ids["job_id"])]
        assert states.count("failed") == 1 and "done" not in states
    assert stray_files(store, ["avatars", f"uploads/{ids['job_id']}/"]) == [], "the failed build left files"


def test_upload_to_an_unwritable_store_is_507_and_leaves_nothing(stack_factory, astronaut):
    from tests.unit.services.conftest import jpeg_bytes, png_bytes

    stack = stack_factory(workers=0)
    store = stack.root / "data" / "store"
    (store / "uploads").write_bytes(b"")
    files = [("photos", ("a.png", png_bytes(astronaut), "image/png")),
             ("photos", ("b.jpg", jpeg_bytes(astronaut[:, ::-1].copy()), "image/jpeg"))]
    with stack.client("a") as client:
        reply = client.post("/v1/avatars", files=files)
        assert reply.status_code == 507, reply.text
        assert "cannot store" in reply.json()["detail"] and str(store) not in reply.json()["detail"]
        assert client.get("/v1/avatars").json()["avatars"] == []
    assert JobQueue(stack.r, "static").depth()["lag"] == 0
    assert stray_files(store, ["uploads"]) == []  # only the blocking file itself


@pytest.fixture
def worker(stack_factory):
    """A worker in this process (so the OS calls can be made to fail) on a real Redis."""
    stack = stack_factory(gateway=False, workers=0)
    settings = WorkerSettings(redis_url=stack.redis.url, data_dir=stack.root / "data",
                              visibility_timeout_s=5.0, max_attempts=2)
    yield Worker(settings, client=stack.r), stack


def run_one(worker: Worker, job: Job) -> None:
    worker.queue.enqueue(job)
    claim = worker.queue.claim(worker.consumer, block_ms=2000)
    assert claim is not None and claim.job.job_id == job.job_id
    worker.run_claim(claim)


def canary(steps: int = 3) -> Job:
    return Job(kind="canary", tenant="tenant-a", args={"steps": steps, "step_s": 0.0}, max_attempts=2)


def test_disk_full_at_publish_fails_the_job_with_the_reason_after_its_retries(worker, monkeypatch):
    w, stack = worker
    real_replace = os.replace

    def full_disk(src, dst, *a, **kw):
        if "jobs" in Path(dst).parts:  # the final rename of the job's artifacts
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real_replace(src, dst, *a, **kw)

    monkeypatch.setattr(storage_module.os, "replace", full_disk)
    job = canary()
    run_one(w, job)
    assert stack.r.hget(f"mm:job:{job.job_id}", "state") == "queued"  # retried once
    claim = w.queue.claim(w.consumer, block_ms=2000)
    w.run_claim(claim)
    fields = stack.r.hgetall(f"mm:job:{job.job_id}")
    assert fields["state"] == "failed" and int(fields["attempts"]) == 2
    assert fields["error"] == f"storage: cannot publish jobs/{job.job_id}: No space left on device"
    assert w.storage.list(f"jobs/{job.job_id}") == []
    assert w.storage.staging_entries() == []


def test_disk_full_while_writing_fails_the_job_and_leaves_no_partial_files(worker, monkeypatch):
    w, stack = worker
    real_write = Path.write_bytes
    writes = []

    def fill_up(self, data):
        writes.append(self.name)
        if len(writes) == 2:  # the second artifact: half written, then the disk is full
            real_write(self, data[: len(data) // 2])
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real_write(self, data)

    monkeypatch.setattr(Path, "write_bytes", fill_up)
    job = canary()
    job.max_attempts = 1
    run_one(w, job)
    fields = stack.r.hgetall(f"mm:job:{job.job_id}")
    assert fields["state"] == "failed"
    assert fields["error"] == "storage: No space left on device", fields["error"]
    assert w.storage.list(f"jobs/{job.job_id}") == []  # nothing published, nothing half-written
    assert w.storage.staging_entries() == []


class Crash(BaseException):
    """The process dying: not an Exception, so nothing in the worker catches it."""


def test_crash_between_publish_and_ack_the_retry_republishes_and_completes_once(stack_factory, monkeypatch):
    """The narrowest window a SIGKILL can hit (artifacts published, job not yet acked), made
    certain in process: the job is reclaimed, republished over the first copy in one rename, and
    completes once with intact artifacts and nothing staged."""
    from services.worker.handlers.canary import canary_payload

    stack = stack_factory(gateway=False, workers=0)
    settings = WorkerSettings(redis_url=stack.redis.url, data_dir=stack.root / "data",
                              visibility_timeout_s=1.0, consumer="first")
    first = Worker(settings, client=stack.r)
    job = canary(steps=3)
    first.queue.enqueue(job)
    claim = first.queue.claim("first", block_ms=2000)

    def die(*_args, **_kw):
        raise Crash
    monkeypatch.setattr(first.queue, "complete", die)
    with pytest.raises(Crash):
        first.run_claim(claim)
    assert first.storage.exists(f"jobs/{job.job_id}/manifest.json")  # published, never acked
    assert stack.r.hget(f"mm:job:{job.job_id}", "state") == "running"

    second = Worker(settings.model_copy(update={"consumer": "second"}), client=stack.r)
    deadline = time.monotonic() + 10
    while (claim := second.queue.claim("second", block_ms=500)) is None:
        assert time.monotonic() < deadline, "the crashed attempt's job was never reclaimed"
    assert claim.reclaimed and claim.job.job_id == job.job_id
    second.run_claim(claim)
    fields = stack.r.hgetall(f"mm:job:{job.job_id}")
    assert fields["state"] == "done" and int(fields["attempts"]) == 2 and fields["owner"] == "second"
    assert [e["state"] for e in job_events(stack, job.job_id)].count("done") == 1
    for step in range(3):
        assert second.storage.get_bytes(f"jobs/{job.job_id}/step_{step:03d}.bin") == \
            canary_payload(job.job_id, step)
    assert second.storage.staging_entries() == []
    assert second.queue.depth() == {"lag": 0, "pending": 0, "dead": 0}

"""The worker in-process on a real Redis: results, failures with reasons, storage faults."""

from __future__ import annotations

import pytest

from services.common.settings import WorkerSettings
from services.platform.avatars import Avatar, AvatarState, AvatarStore
from services.platform.connection import connect
from services.platform.jobs import Job, JobState
from services.worker.main import Worker


@pytest.fixture
def worker(redis_server, tmp_path):
    client = connect(redis_server.url)
    client.flushall()
    settings = WorkerSettings(redis_url=redis_server.url, data_dir=tmp_path / "data",
                              consumer="unit-worker", visibility_timeout_s=5, max_attempts=2)
    yield Worker(settings, client)
    client.close()


def _run_one(worker: Worker) -> None:
    claim = worker.queue.claim(worker.consumer, block_ms=100)
    assert claim is not None
    worker.run_claim(claim)


def test_canary_job_publishes_its_files_and_finishes_done(worker):
    job = worker.queue.enqueue(Job(kind="canary", tenant="t", args={"steps": 3, "step_s": 0}))
    _run_one(worker)
    done = worker.queue.jobs.get(job.job_id)
    assert done.state is JobState.done and done.progress == 1.0
    assert sorted(done.result["assets"]) == ["manifest.json", "step_000.bin", "step_001.bin", "step_002.bin"]
    assert worker.storage.list(f"jobs/{job.job_id}") == [
        f"jobs/{job.job_id}/{n}" for n in sorted(done.result["assets"])
    ]
    assert worker.storage.staging_entries() == []


@pytest.mark.parametrize("keep", [False, True])
def test_uploads_are_deleted_after_a_successful_job_unless_kept(worker, keep):
    worker.settings.keep_uploads = keep
    done = worker.queue.enqueue(Job(kind="canary", tenant="t", args={"steps": 1, "step_s": 0}))
    failed = worker.queue.enqueue(Job(kind="canary", tenant="t", args={"steps": 1000}))
    for job in (done, failed):
        worker.storage.put_bytes(f"uploads/{job.job_id}/photo_00.png", b"a face")
    _run_one(worker)
    _run_one(worker)
    assert worker.queue.jobs.get(done.job_id).state is JobState.done
    assert worker.storage.exists(f"uploads/{done.job_id}/photo_00.png") is keep
    assert worker.storage.exists(f"uploads/{failed.job_id}/photo_00.png")  # kept for a retry or DELETE


def test_bad_arguments_fail_at_once_with_the_reason(worker):
    job = worker.queue.enqueue(Job(kind="canary", tenant="t", args={"steps": 1000}))
    _run_one(worker)
    failed = worker.queue.jobs.get(job.job_id)
    assert failed.state is JobState.failed and failed.attempts == 1
    assert "steps must be 1..100" in failed.error
    assert worker.queue.depth()["dead"] == 1


def _avatar_job(worker: Worker, photos: list[str]) -> tuple[Avatar, Job]:
    avatar = AvatarStore(worker.r).create(Avatar(tenant="t"))
    job = worker.queue.enqueue(Job(kind="avatar.build", tenant="t", avatar_id=avatar.avatar_id,
                                   max_attempts=2, args={"photos": photos, "style": "none", "face_model": "builtin"}))
    return avatar, job


def test_missing_upload_fails_the_build_and_marks_the_avatar_failed(worker):
    avatar, job = _avatar_job(worker, ["uploads/nothing/photo_00.png"])
    _run_one(worker)
    assert worker.queue.jobs.get(job.job_id).state is JobState.failed
    stored = AvatarStore(worker.r).get(avatar.avatar_id)
    assert stored.state is AvatarState.failed and "missing from storage" in stored.error


def test_unwritable_storage_fails_the_job_with_a_storage_reason_and_serves_nothing(worker, astronaut):
    import cv2

    keys = []
    for i, image in enumerate((astronaut, astronaut[:, ::-1].copy())):
        ok, png = cv2.imencode(".png", image[..., ::-1])
        worker.storage.put_bytes(f"uploads/j/photo_{i}.png", png.tobytes())
        keys.append(f"uploads/j/photo_{i}.png")
    # A file where the avatars folder should be: publishing cannot create avatars/<id>.
    worker.storage.put_bytes("avatars", b"not a folder")
    avatar, job = _avatar_job(worker, keys)
    _run_one(worker)  # attempt 1 fails, requeued
    assert worker.queue.jobs.get(job.job_id).state is JobState.queued
    _run_one(worker)  # attempt 2 fails for good
    failed = worker.queue.jobs.get(job.job_id)
    assert failed.state is JobState.failed and failed.error.startswith("storage:"), failed.error
    stored = AvatarStore(worker.r).get(avatar.avatar_id)
    assert stored.state is AvatarState.failed and stored.assets == []
    assert worker.storage.staging_entries() == []


def test_the_worker_loop_touches_its_heartbeat_file(redis_server, tmp_path):
    import threading
    import time

    beat = tmp_path / "heartbeat"
    settings = WorkerSettings(redis_url=redis_server.url, data_dir=tmp_path / "data", consumer="beat",
                              poll_block_ms=50, heartbeat_file=beat)
    w = Worker(settings, connect(redis_server.url))
    thread = threading.Thread(target=w.run_forever, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 5
        while not beat.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert beat.exists(), "the liveness probe's file was never written"
        first = beat.stat().st_mtime_ns
        time.sleep(0.3)
        assert beat.stat().st_mtime_ns > first, "the heartbeat file is not refreshed while idle"
    finally:
        w.stopping.set()
        thread.join(5)

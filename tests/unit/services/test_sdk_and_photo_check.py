"""The SDK against the real app in-process (TestClient transport), and the per-photo check."""

from __future__ import annotations

import numpy as np
import pytest

from clients.python import ApiError, JobFailed, MagicMirrorClient
from services.common.settings import WorkerSettings
from services.platform.jobs import Job
from services.worker.main import Worker
from tests.unit.services.conftest import KEYS, png_bytes


@pytest.fixture
def sdk(client):
    with MagicMirrorClient("http://testserver", KEYS["a"], transport=client._transport) as mm:
        yield mm


def _worker(client) -> Worker:
    services = client.app.state.services
    settings = WorkerSettings(redis_url="redis://unused", data_dir=services.settings.data_dir,
                              consumer="unit")
    return Worker(settings, services.redis)


def test_sdk_follows_a_job_and_downloads_its_assets(client, sdk, tmp_path):
    services = client.app.state.services
    job = services.queue.enqueue(Job(kind="canary", tenant="tenant-a", args={"steps": 2, "step_s": 0}))
    worker = _worker(client)
    worker.run_claim(worker.queue.claim("unit", block_ms=100))
    events = []
    final = sdk.wait_job(job.job_id, on_event=events.append)
    assert final["state"] == "done" and [e["state"] for e in events][-1] == "done"
    assert events[0]["state"] == "queued" and len(events) >= 4
    paths = sdk.download_job_assets(job.job_id, tmp_path)
    assert sorted(p.name for p in paths) == sorted(final["assets"])
    assert not list(tmp_path.glob("*.part"))


def test_sdk_raises_api_and_job_errors_with_the_servers_reason(client, sdk, tmp_path):
    with pytest.raises(ApiError) as err:
        sdk.get_avatar("nope")
    assert err.value.status == 404 and "no avatar" in err.value.detail
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(ApiError) as err:
        sdk.create_avatar([bad, bad])
    assert err.value.status == 422 and "photo 1 (bad.png)" in err.value.detail
    services = client.app.state.services
    job = services.queue.enqueue(Job(kind="canary", tenant="tenant-a", args={"steps": 0}))
    worker = _worker(client)
    worker.run_claim(worker.queue.claim("unit", block_ms=100))
    with pytest.raises(JobFailed, match="steps must be"):
        sdk.wait_job(job.job_id)


def test_photo_check_finds_the_face_and_its_turn(client, sdk, astronaut, tmp_path):
    front, mirror, blank = tmp_path / "a.png", tmp_path / "m.png", tmp_path / "blank.png"
    front.write_bytes(png_bytes(astronaut))
    mirror.write_bytes(png_bytes(astronaut[:, ::-1].copy()))
    blank.write_bytes(png_bytes(np.full((256, 256, 3), 128, np.uint8)))
    a, m = sdk.check_photo(front), sdk.check_photo(mirror)
    assert a["face_found"] and a["faces"] == 1 and a["message"] == "ok"
    assert abs(a["yaw_deg"]) < 45 and abs(a["yaw_deg"] + m["yaw_deg"]) < 5  # mirroring flips the turn
    assert abs(a["pitch_deg"] - m["pitch_deg"]) < 5
    none = sdk.check_photo(blank)
    assert not none["face_found"] and none["faces"] == 0 and "no face" in none["message"]

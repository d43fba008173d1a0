"""The REST API in-process on a real Redis: auth, tenant isolation, validation before enqueue,
limits with messages saying what to fix, and nothing left behind on rejection."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest

from services.platform.jobs import JobState
from tests.unit.services.conftest import auth, jpeg_bytes, png_bytes


def bomb_png(width: int = 30_000, height: int = 30_000) -> bytes:
    """A tiny PNG whose header claims width × height pixels (a decompression bomb)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) \
        + chunk(b"IEND", b"")


@pytest.fixture
def photos(astronaut):
    return [("photos", ("front.png", png_bytes(astronaut), "image/png")),
            ("photos", ("mirror.jpg", jpeg_bytes(astronaut[:, ::-1].copy()), "image/jpeg"))]


def _leftovers(client) -> tuple[list[str], list[str]]:
    services = client.app.state.services
    keys = sorted(k for k in services.redis.keys("mm:*") if not k.startswith("mm:rate:"))
    stored = [k for k in services.storage.list("uploads")] + services.storage.staging_entries()
    return keys, stored


def test_create_avatar_enqueues_a_build_job_the_tenant_can_see(client, photos):
    reply = client.post("/v1/avatars", files=photos, data={"style": "comic", "seed": "7", "shape_style": "big_head"},
                        headers=auth())
    assert reply.status_code == 202, reply.text
    assert 'mm_jobs_created_total{kind="avatar.build"} 1.0' in client.get("/metrics").text
    ids = reply.json()
    job = client.get(f"/v1/jobs/{ids['job_id']}", headers=auth()).json()
    assert (job["state"], job["kind"], job["avatar_id"]) == ("queued", "avatar.build", ids["avatar_id"])
    avatar = client.get(f"/v1/avatars/{ids['avatar_id']}", headers=auth()).json()
    assert (avatar["state"], avatar["style"], avatar["job_id"]) == ("building", "comic", ids["job_id"])
    assert [a["avatar_id"] for a in client.get("/v1/avatars", headers=auth()).json()["avatars"]] == \
        [ids["avatar_id"]]
    stored = client.app.state.services.storage.list(f"uploads/{ids['job_id']}")
    assert [s.rsplit("/", 1)[1] for s in stored] == ["photo_00.png", "photo_01.jpg"]
    queue = client.app.state.services.queue
    assert queue.depth()["lag"] == 1 and queue.jobs.get(ids["job_id"]).args["seed"] == 7
    assert queue.jobs.get(ids["job_id"]).args["shape_style"] == "big_head"


def test_other_tenants_ids_are_404_and_no_key_is_401(client, photos):
    ids = client.post("/v1/avatars", files=photos, headers=auth("a")).json()
    a, j = ids["avatar_id"], ids["job_id"]
    calls = [("GET", f"/v1/avatars/{a}"), ("GET", f"/v1/avatars/{a}/assets/regular.glb"),
             ("GET", f"/v1/avatars/{a}/jobs"),
             ("DELETE", f"/v1/avatars/{a}"), ("GET", f"/v1/jobs/{j}"), ("GET", f"/v1/jobs/{j}/events"),
             ("GET", f"/v1/jobs/{j}/assets/weights.json")]
    for method, path in calls:
        assert client.request(method, path, headers=auth("b")).status_code == 404, path
        assert client.request(method, path).status_code == 401, path
        assert client.request(method, path, headers={"X-API-Key": "wrong"}).status_code == 401, path
    video = {"video": ("v.mp4", b"\0" * 10, "video/mp4")}
    assert client.post(f"/v1/avatars/{a}/videos", files=video, headers=auth("b")).status_code == 404
    assert client.get("/v1/avatars", headers=auth("b")).json()["avatars"] == []
    assert client.get("/v1/avatars").status_code == 401
    assert client.get(f"/v1/avatars/{a}", headers=auth("a")).status_code == 200  # untouched


def _reject(client, files, status: int, words: list[str], **data) -> None:
    before = _leftovers(client)
    reply = client.post("/v1/avatars", files=files, data=data, headers=auth())
    assert reply.status_code == status, reply.text
    detail = reply.json()["detail"]
    for word in words:
        assert word in detail, detail
    assert _leftovers(client) == before, "a rejected upload left something behind"


def test_bad_photos_are_refused_naming_the_photo_and_leave_nothing(client, photos, astronaut):
    good = photos[0]
    _reject(client, [good, ("photos", ("notes.txt", b"hello, not an image", "text/plain"))], 422,
            ["photo 2", "notes.txt", "not an image"])
    truncated = jpeg_bytes(astronaut)[:2000]
    _reject(client, [("photos", ("cut.jpg", truncated, "image/jpeg")), good], 422, ["photo 1", "cut.jpg"])
    _reject(client, [good, ("photos", ("bomb.png", bomb_png(), "image/png"))], 422, ["photo 2", "pixels"])
    _reject(client, [good, ("photos", ("empty.jpg", b"", "image/jpeg"))], 422, ["photo 2", "empty"])
    tiny = png_bytes(np.zeros((20, 20, 3), np.uint8))
    _reject(client, [good, ("photos", ("tiny.png", tiny, "image/png"))], 422, ["photo 2", "too small"])


def test_photo_counts_and_options_are_checked(client, photos):
    _reject(client, photos[:1], 422, ["at least 2"])
    _reject(client, photos * 7, 413, ["at most 12", "got 14"])
    _reject(client, photos, 422, ["face_model"], face_model="nonsense")
    _reject(client, photos, 422, ["texture_size"], texture_size="999")
    _reject(client, photos, 422, ["style"], style="../../etc")
    _reject(client, photos, 422, ["seed"], seed="-4")
    _reject(client, photos, 422, ["shape_style", "classic"], shape_style="cubist")


def test_byte_limits_per_photo_and_per_request(make_client, photos):
    client = make_client(max_photo_bytes=50_000, max_photos=2)
    _reject(client, photos, 413, ["photo 1", "front.png", "smaller"])
    huge = [("photos", (f"p{i}.png", b"\0" * 400_000, "image/png")) for i in range(3)]
    reply = client.post("/v1/avatars", files=huge, headers=auth())
    assert reply.status_code == 413 and "request body larger" in reply.json()["detail"]


def test_rate_limit_per_key_answers_429_with_retry_after(make_client):
    client = make_client(requests_per_minute=3)
    codes = [client.get("/v1/avatars", headers=auth()).status_code for _ in range(5)]
    assert codes[:3] == [200, 200, 200] and codes[3:] == [429, 429]
    reply = client.get("/v1/avatars", headers=auth())
    assert "requests in 60 s" in reply.json()["detail"] and int(reply.headers["Retry-After"]) > 0
    assert client.get("/v1/avatars", headers=auth("b")).status_code == 200  # per key


def test_video_for_a_building_avatar_is_409_and_unknown_ids_404(client, photos):
    ids = client.post("/v1/avatars", files=photos, headers=auth()).json()
    video = {"video": ("v.mp4", b"\0" * 100, "video/mp4")}
    reply = client.post(f"/v1/avatars/{ids['avatar_id']}/videos", files=video, headers=auth())
    assert reply.status_code == 409 and "wait for its build job" in reply.json()["detail"]
    assert client.get("/v1/avatars/unknown", headers=auth()).status_code == 404
    assert client.get("/v1/jobs/unknown", headers=auth()).status_code == 404


def test_delete_removes_record_jobs_uploads_and_outputs(client, photos):
    before = _leftovers(client)
    ids = client.post("/v1/avatars", files=photos, headers=auth()).json()
    storage = client.app.state.services.storage
    storage.put_bytes(f"avatars/{ids['avatar_id']}/regular.glb", b"glTF")
    assert client.delete(f"/v1/avatars/{ids['avatar_id']}", headers=auth()).status_code == 204
    assert client.get(f"/v1/avatars/{ids['avatar_id']}", headers=auth()).status_code == 404
    assert client.get(f"/v1/jobs/{ids['job_id']}", headers=auth()).status_code == 404
    assert storage.list(f"uploads/{ids['job_id']}") == [] and storage.list("avatars") == []
    keys, stored = _leftovers(client)
    # The queue keeps the entry until a worker claims it, finds no job and acks it.
    assert ([k for k in keys if k != "mm:queue:static"], stored) == before


def test_health_ready_metrics_and_openapi(client):
    assert client.get("/healthz").json() == {"status": "ok"}
    ready = client.get("/readyz")
    assert ready.status_code == 200 and ready.json()["checks"] == {"redis": "ok", "storage": "ok"}
    client.get("/v1/avatars", headers=auth())
    text = client.get("/metrics").text
    assert 'mm_http_requests_total{method="GET",route="/v1/avatars",status="200"}' in text
    assert 'mm_queue_entries{kind="lag",queue="static"}' in text
    assert "mm_jobs_created_total" in text
    schema = client.get("/openapi.json").json()
    assert schema["components"]["securitySchemes"]["APIKeyHeader"]["name"] == "X-API-Key"
    for path in ("/v1/avatars", "/v1/avatars/{avatar_id}/videos", "/v1/photos/check",
                 "/v1/jobs/{job_id}/events", "/v1/jobs/{job_id}/assets/{name}"):
        assert path in schema["paths"]


def test_job_state_enum_matches_the_api_description():
    assert [s.value for s in JobState] == ["queued", "running", "done", "failed"]


def _tiny_video(path, seconds: float, fps: int = 10, size: int = 64) -> bytes:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (size, size))
    for i in range(int(seconds * fps)):
        writer.write(np.full((size, size, 3), i % 255, np.uint8))
    writer.release()
    return path.read_bytes()


def test_video_limits_and_bad_videos_for_a_ready_avatar(make_client, photos, tmp_path):
    from services.platform.avatars import AvatarState

    client = make_client(max_video_seconds=2.0)
    ids = client.post("/v1/avatars", files=photos, headers=auth()).json()
    client.app.state.services.avatars.update(ids["avatar_id"], state=AvatarState.ready)
    url = f"/v1/avatars/{ids['avatar_id']}/videos"
    before = _leftovers(client)
    long_video = _tiny_video(tmp_path / "long.mp4", seconds=3.0)
    reply = client.post(url, files={"video": ("long.mp4", long_video, "video/mp4")}, headers=auth())
    assert reply.status_code == 413 and "longer than 2 s" in reply.json()["detail"]
    reply = client.post(url, files={"video": ("junk.mp4", b"\0" * 5000, "video/mp4")}, headers=auth())
    detail = reply.json()["detail"]
    assert reply.status_code == 422 and detail.startswith("video (junk.mp4): ") and "/" not in detail, detail
    assert _leftovers(client) == before
    short = _tiny_video(tmp_path / "short.mp4", seconds=1.0)
    reply = client.post(url, files={"video": ("short.mp4", short, "video/mp4")}, headers=auth())
    assert reply.status_code == 202, reply.text
    job = client.get(f"/v1/jobs/{reply.json()['job_id']}", headers=auth()).json()
    assert (job["kind"], job["state"], job["avatar_id"]) == ("video.translate", "queued", ids["avatar_id"])
    listed = client.get(f"/v1/avatars/{ids['avatar_id']}/jobs", headers=auth()).json()["jobs"]
    assert [j["kind"] for j in listed] == ["video.translate", "avatar.build"]
    assert client.get(f"/v1/avatars/{ids['avatar_id']}/jobs", headers=auth("b")).status_code == 404


def test_job_events_resume_after_last_event_id(client):
    from services.platform.jobs import Job

    queue = client.app.state.services.queue
    job = queue.enqueue(Job(kind="canary", tenant="tenant-a"))
    claim = queue.claim("w", block_ms=100)
    queue.progress(claim, "half", 0.5)
    queue.complete(claim)

    def events(headers):
        text = client.get(f"/v1/jobs/{job.job_id}/events", headers={**auth(), **headers}).text
        blocks = [b for b in text.split("\n\n") if "data: " in b]
        return [(b.split("id: ")[1].split("\n")[0], b.split("data: ")[1]) for b in blocks]

    everything = events({})
    assert [json.loads(d)["state"] for _, d in everything] == ["queued", "running", "running", "done"]
    rest = events({"Last-Event-ID": everything[1][0]})
    assert [json.loads(d)["progress"] for _, d in rest] == [0.5, 1.0]


def test_a_chunked_body_over_the_limit_is_refused(make_client):
    client = make_client(max_photo_bytes=100_000, max_photos=2)

    def body():
        yield (b'--zzz\r\nContent-Disposition: form-data; name="photo"; filename="a.png"\r\n'
               b"Content-Type: image/png\r\n\r\n")
        for _ in range(40):  # 40 × 64 kB, no Content-Length: the middleware must count
            yield b"x" * 65536

    reply = client.post("/v1/photos/check", content=body(), headers={
        **auth(), "Content-Type": "multipart/form-data; boundary=zzz"})
    assert reply.status_code == 413 and "larger than 1.1 MB" in reply.json()["detail"]


def test_the_built_web_client_is_served_at_the_root(redis_server, tmp_path):
    from fastapi.testclient import TestClient

    from services.common.settings import GatewaySettings
    from services.gateway.app import create_app

    dist = tmp_path / "dist"
    dist.mkdir()
    (dist / "index.html").write_text("<html>magic mirror client</html>")
    settings = GatewaySettings(redis_url=redis_server.url, data_dir=tmp_path / "data", web_dist=dist)
    with TestClient(create_app(settings)) as client:
        assert "magic mirror client" in client.get("/").text
        assert client.get("/healthz").json() == {"status": "ok"}  # routes still win


def test_reference_style_needs_and_stores_a_valid_reference_image(client, photos, astronaut):
    ref = ("reference", ("painting.jpg", jpeg_bytes(astronaut[::2, ::2].copy()), "image/jpeg"))
    _reject(client, photos, 422, ["style=reference needs"], style="reference")
    _reject(client, photos + [ref], 422, ["only with style=reference"], style="comic")
    _reject(client, photos + [("reference", ("r.png", b"junk", "image/png"))], 422,
            ["reference (r.png)", "not an image"], style="reference")
    reply = client.post("/v1/avatars", files=photos + [ref], data={"style": "reference"}, headers=auth())
    assert reply.status_code == 202, reply.text
    job = client.app.state.services.queue.jobs.get(reply.json()["job_id"])
    assert job.args["style"] == "reference" and job.args["reference"].endswith("/reference.jpg")
    assert client.app.state.services.storage.exists(job.args["reference"])
    assert len(job.args["photos"]) == 2


def test_one_style_default_and_a_random_style_records_its_seed(client, photos):
    """The REST default is the library's (BuildOptions.style); style=random without a seed gets a
    random seed that the job records, so the build can be repeated."""
    from magicmirror.avatar.build import BuildOptions

    jobs = client.app.state.services.queue.jobs
    plain = client.post("/v1/avatars", files=photos, headers=auth()).json()
    assert jobs.get(plain["job_id"]).args["style"] == BuildOptions.style
    seeds = set()
    for _ in range(3):
        ids = client.post("/v1/avatars", files=photos, data={"style": "random"}, headers=auth()).json()
        seed = jobs.get(ids["job_id"]).args["seed"]
        assert isinstance(seed, int) and 0 <= seed < 2**31
        seeds.add(seed)
    assert len(seeds) > 1  # 3 draws from 2^31 seeds: equal ones would mean a fixed seed

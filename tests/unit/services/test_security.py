"""The gateway as an attacker meets it: no body byte read before the key is checked, failed
keys throttled per address, security headers, ids that are not ids answer 404 (never a Redis
error), video length counted, 40-Mpx photos decoded small, live tickets spent once."""

from __future__ import annotations

import asyncio
import io
import threading

import httpx
import pytest
from PIL import Image

from services.gateway.security import AuthThrottle
from tests.unit.media.test_video_limits import mp4, raw_mjpeg
from tests.unit.services.conftest import KEYS, auth
from tests.unit.services.test_gateway_api import photos  # noqa: F401 - fixture

MB = 1_000_000


def _post_huge_body(app, headers: list[tuple[bytes, bytes]], total: int = 100 * MB):
    """POST a `total`-byte multipart body to /v1/avatars straight through ASGI, 64 kB a
    message; (status, bytes the app pulled) once the app has answered."""
    pulled = 0
    status: list[int] = []

    async def receive():
        nonlocal pulled
        if status or pulled >= total:
            return {"type": "http.disconnect"}
        pulled += 65536
        return {"type": "http.request", "body": b"x" * 65536, "more_body": pulled < total}

    async def send(message):
        if message["type"] == "http.response.start":
            status.append(message["status"])

    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST",
             "scheme": "http", "path": "/v1/avatars", "raw_path": b"/v1/avatars", "query_string": b"",
             "root_path": "", "client": ("192.0.2.7", 40000), "server": ("127.0.0.1", 8000),
             "headers": [(b"host", b"127.0.0.1"), (b"content-length", str(total).encode()),
                         (b"content-type", b"multipart/form-data; boundary=b"), *headers]}
    asyncio.run(app(scope, receive, send))
    return status[0], pulled


@pytest.mark.parametrize("headers", [[], [(b"x-api-key", b"not-a-key-of-anyone-00000")]],
                         ids=["no key", "bad key"])
def test_a_100_mb_body_without_a_valid_key_is_refused_before_1_mb_is_read(client, headers):
    status, pulled = _post_huge_body(client.app, headers)
    assert status == 401 and pulled < MB, (status, pulled)


def test_failed_keys_are_throttled_per_address_with_retry_after(make_client):
    client = make_client(auth_failures_per_minute=5)
    for _ in range(5):
        assert client.get("/v1/avatars", headers={"X-API-Key": "guess"}).status_code == 401
    refused = client.get("/v1/avatars", headers=auth("a"))  # a right key too: guessing pays
    assert refused.status_code == 429 and 1 <= int(refused.headers["Retry-After"]) <= 60
    assert client.post("/v1/photos/check", headers={"X-API-Key": "guess"}).status_code == 429

    async def from_elsewhere():
        async with httpx.AsyncClient(transport=httpx.ASGITransport(client.app, client=("192.0.2.8", 1)),
                                     base_url="http://gw") as c:
            return (await c.get("/v1/avatars", headers=auth("a"))).status_code

    assert asyncio.run(from_elsewhere()) == 200


def test_throttle_window_ends_and_memory_is_bounded():
    throttle = AuthThrottle(limit=2, window_s=10.0, max_addresses=3)
    throttle.failed("a", now=0.0)
    throttle.failed("a", now=1.0)
    assert throttle.retry_after("a", now=2.0) == 8 and throttle.retry_after("a", now=10.0) == 0
    for i in range(10):
        throttle.failed(f"x{i}", now=20.0)
    assert len(throttle._failures) <= 3


def test_every_answer_has_the_security_headers(client):
    for reply in (client.get("/healthz"), client.get("/v1/avatars"), client.get("/v1/avatars", headers=auth()),
                  client.get("/docs")):
        h = reply.headers
        assert h["x-content-type-options"] == "nosniff" and h["referrer-policy"] == "no-referrer"
        csp = h["content-security-policy"]
        assert "frame-ancestors 'none'" in csp and "default-src 'self'" in csp and "http" not in csp
        assert "connect-src 'self' blob:" in csp  # GLTFLoader fetches GLB textures from blob: URLs
        assert "'unsafe-eval'" not in csp
        assert "server" not in h
    page_csp = client.get("/healthz").headers["content-security-policy"]
    assert "script-src 'self' 'wasm-unsafe-eval';" in page_csp  # WebAssembly (meshoptimizer), not eval


@pytest.mark.parametrize("suffix", [":jobs", ":events", "/x", "%00", "A" * 1000, ""])
def test_ids_that_are_not_ids_answer_404_for_every_tenant(client, photos, suffix):  # noqa: F811
    ids = client.post("/v1/avatars", files=photos, headers=auth("a")).json()
    a, j = ids["avatar_id"], ids["job_id"]
    bad_a, bad_j = (a + suffix, j + suffix) if suffix else ("A" * 1000, "z" * 32)
    for tenant in ("a", "b"):
        for method, path in [("GET", f"/v1/avatars/{bad_a}"), ("GET", f"/v1/avatars/{bad_a}/jobs"),
                             ("DELETE", f"/v1/avatars/{bad_a}"), ("GET", f"/v1/jobs/{bad_j}"),
                             ("GET", f"/v1/jobs/{bad_j}/events"),
                             ("GET", f"/v1/avatars/{bad_a}/assets/regular.glb")]:
            status = client.request(method, path, headers=auth(tenant)).status_code
            assert status == 404, (method, path[:80], tenant, status)
    assert client.get(f"/v1/avatars/{a}", headers=auth("a")).status_code == 200  # untouched


@pytest.mark.parametrize("make", [lambda p: raw_mjpeg(p / "long.mjpg", seconds=120),
                                  lambda p: raw_mjpeg(p / "long.mp4", seconds=120),
                                  lambda p: mp4(p / "fast.mp4", fps=2000, n=200)],
                         ids=["120 s mjpg", "120 s mjpeg named mp4", "2000 fps"])
def test_videos_over_the_counted_limits_are_refused(make_client, photos, tmp_path, make):  # noqa: F811
    from services.platform.avatars import AvatarState

    client = make_client()
    ids = client.post("/v1/avatars", files=photos, headers=auth()).json()
    client.app.state.services.avatars.update(ids["avatar_id"], state=AvatarState.ready)
    path = make(tmp_path)
    reply = client.post(f"/v1/avatars/{ids['avatar_id']}/videos", headers=auth(),
                        files={"video": (path.name, path.read_bytes(), "video/mp4")})
    assert reply.status_code == 413, reply.text
    assert "longer than 60 s" in reply.json()["detail"] or "frames per second" in reply.json()["detail"]


def _big_jpeg(width: int = 7000, height: int = 5700) -> bytes:
    """A 39.9-Mpx JPEG (under the 40-Mpx limit): a smooth ramp, so it compresses to ~1 MB."""
    ramp = Image.linear_gradient("L").resize((width, height)).convert("RGB")
    buf = io.BytesIO()
    ramp.save(buf, format="JPEG", quality=70)
    return buf.getvalue()


def test_three_40_mpx_uploads_at_once_stay_within_the_memory_budget(client, bounded_rss):
    data = _big_jpeg()
    files = [("photos", (f"p{i}.jpg", data, "image/jpeg")) for i in range(2)]

    async def three():
        transport = httpx.ASGITransport(client.app)
        async with httpx.AsyncClient(transport=transport, base_url="http://gw", timeout=120) as c:
            return await asyncio.gather(*(c.post("/v1/avatars", files=files, headers=auth())
                                          for _ in range(3)))

    # Measured from the second round: the first one also pays, once per process, the thread
    # pool's threads and their malloc arenas (RSS grew 73 or 195 MB, by whether the decodes
    # landed on fresh arenas), as making the test image is not the gateway's cost either.
    asyncio.run(three())
    bounded_rss.reset()
    replies = asyncio.run(three())
    assert [r.status_code for r in replies] == [202] * 3, [r.text for r in replies]
    # Unreduced, three 39.9-Mpx decodes at once (RGB + the array copy) are ~700 MB.
    print(f"peak RSS growth {bounded_rss.grown_mb():.0f} MB")
    assert bounded_rss.grown_mb() < 150, bounded_rss.grown_mb()


@pytest.fixture
def bounded_rss():
    """Peak-RSS growth of this process since reset(), sampled every 5 ms (ru_maxrss cannot be
    reset, so the peak is watched from /proc)."""
    class Watch:
        def __init__(self):
            self.base = self.peak = self._rss()
            self.stop = threading.Event()
            self.thread = threading.Thread(target=self._run, daemon=True)
            self.thread.start()

        @staticmethod
        def _rss() -> float:
            with open("/proc/self/statm") as f:
                return int(f.read().split()[1]) * 4096 / 1e6

        def _run(self):
            while not self.stop.wait(0.005):
                self.peak = max(self.peak, self._rss())

        def reset(self):
            self.base = self.peak = self._rss()

        def grown_mb(self) -> float:
            return self.peak - self.base

    watch = Watch()
    yield watch
    watch.stop.set()


def test_a_live_ticket_opens_one_session_once(client):
    from services.platform import keys

    reply = client.post("/v1/live/tickets", headers=auth("a"))
    assert reply.status_code == 200 and keys.is_id(reply.json()["ticket"])
    ticket = reply.json()["ticket"]
    r = client.app.state.services.redis
    assert r.get(keys.live_ticket_key(ticket)) == "tenant-a" and 0 < r.ttl(keys.live_ticket_key(ticket)) <= 30
    assert client.post("/v1/live/tickets").status_code == 401
    url = "/v1/avatars/" + "0" * 32 + "/live?ticket=" + ticket
    with client.websocket_connect(url) as ws:  # spent here: the avatar is unknown, so 4404
        ws.receive_bytes()
        assert ws.receive()["code"] == 4404
    with client.websocket_connect(url) as ws:  # the same ticket again: refused as a bad key
        ws.receive_bytes()
        assert ws.receive()["code"] == 4401
    with client.websocket_connect("/v1/avatars/" + "0" * 32 + f"/live?key={KEYS['a']}") as ws:
        ws.receive_bytes()  # a key in the URL is no longer accepted
        assert ws.receive()["code"] == 4401


def test_uploads_are_not_kept_readable_by_others(client, photos):  # noqa: F811
    ids = client.post("/v1/avatars", files=photos, headers=auth()).json()
    storage = client.app.state.services.storage
    files = [storage.local_path(k) for k in storage.list(f"uploads/{ids['job_id']}")]
    assert files and all(p.stat().st_mode & 0o077 == 0 for p in files), [oct(p.stat().st_mode) for p in files]
    assert (storage.root.stat().st_mode & 0o077) == 0
